//! Direct sums of Eq. 1 over threats in structure-of-arrays form, and multipole expansions at
//! many points: a portable kernel and an AVX2 + FMA kernel chosen at run time.
//!
//! [`Kernel::direct`] sums at one point; [`Kernel::direct_many`] and [`Kernel::expand_many`]
//! serve a group of up to [`MANY`] points (the grouped traversal of [`super::tree::Tree`]), with
//! the points in the lanes. In every case a lane's arithmetic is that of its own point.
//!
//! Both kernels have the same shape: blocks of 8 threats are summed as 4 lanes of pairs with one
//! division per pair, `a / x + b / y = (a y + b x) / (x y)` (the division is the bottleneck),
//! then at most one block of 4 with one division per term, then a scalar tail. Each lane has its
//! own accumulator and the lanes are combined in a fixed order, so a kernel's result depends on
//! its input only (not on the thread or the caller). The two kernels may differ in the last bits
//! (FMA rounds once where the portable kernel rounds twice); both are within the rounding bound
//! of the module docs of [`crate::field`] ("Rounding").
//!
//! When a product `x y` of a block is not a normal number in `[PAIR_MIN, PAIR_MAX]` (a threat at
//! or extremely near the query point, or absurdly far, or NaN), the whole slice is summed term
//! by term instead, so `s / 0 = +inf` on a threat survives.

use crate::geom::Vec2;

/// Products of two `d^4` outside `[PAIR_MIN, PAIR_MAX]` make the kernels sum term by term.
const PAIR_MIN: f64 = 1e-290;
/// See [`PAIR_MIN`].
const PAIR_MAX: f64 = 1e290;

/// Which direct-sum kernel a field uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Kernel {
    /// Plain `f64` arithmetic, any target.
    Portable,
    /// AVX2 + FMA (4 lanes). Only constructed by [`Kernel::detect`] / [`Kernel::avx2`] after the
    /// CPU was found to support both.
    #[cfg(target_arch = "x86_64")]
    Avx2Fma,
    /// AVX2 + FMA for single points, AVX-512F (8 lanes) for groups of points
    /// ([`Kernel::direct_many`], [`Kernel::expand_many`]). Only constructed by
    /// [`Kernel::detect`] / [`Kernel::avx512`] after the CPU was found to support all three.
    #[cfg(target_arch = "x86_64")]
    Avx512,
}

impl Kernel {
    /// The fastest kernel this CPU supports.
    pub(crate) fn detect() -> Kernel {
        Kernel::avx512().or_else(Kernel::avx2).unwrap_or(Kernel::Portable)
    }

    /// The AVX-512 kernel, if this CPU has AVX-512F besides AVX2 and FMA.
    pub(crate) fn avx512() -> Option<Kernel> {
        #[cfg(target_arch = "x86_64")]
        {
            if Kernel::avx2().is_some() && std::is_x86_feature_detected!("avx512f") {
                return Some(Kernel::Avx512);
            }
        }
        None
    }

    /// Whether this kernel runs the AVX2 + FMA code (single points, moments).
    #[cfg(target_arch = "x86_64")]
    pub(crate) fn has_avx2(self) -> bool {
        matches!(self, Kernel::Avx2Fma | Kernel::Avx512)
    }

    /// The AVX2 + FMA kernel, if this CPU has both.
    pub(crate) fn avx2() -> Option<Kernel> {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
                return Some(Kernel::Avx2Fma);
            }
        }
        None
    }

    /// Eq. 1 over the threats `(xs[k], ys[k])` of strengths `ss[k] > 0` at `p`: `sum s / d^4`.
    /// A threat exactly at `p` gives `+inf`.
    #[inline]
    pub(crate) fn direct(self, xs: &[f64], ys: &[f64], ss: &[f64], p: Vec2) -> f64 {
        let n = xs.len().min(ys.len()).min(ss.len());
        let (xs, ys, ss) = (&xs[..n], &ys[..n], &ss[..n]);
        match self {
            Kernel::Portable => direct_portable(xs, ys, ss, p),
            // SAFETY: `Avx2Fma` and `Avx512` exist only once `avx2` and `fma` were detected on
            // this CPU.
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2Fma | Kernel::Avx512 => unsafe { avx2::direct(xs, ys, ss, p) },
        }
    }
}

/// Most multipole order [`Kernel::expand_many`] handles (that of the tree).
pub(crate) const MAX_ORDER: usize = super::tree::ORDER;

impl Kernel {
    /// The order-`q` expansion of one node at up to [`MANY`] points, `u_j = (ux[j], uy[j]) =
    /// p_j - c` (`g` of them, `g <= MANY`): `|u|^-4 sum_{n,m<=q} a_n conj(a_m) M~_nm`,
    /// `a_n = (n + 1) w^n`, `w = scale / u`, with the moments `mom` laid out as in the tree
    /// (`M~_nm`, `m <= n`, at complex index `n (n + 1) / 2 + m`, re/im interleaved). `false` for
    /// the portable kernel (the caller evaluates point by point). Each lane depends on its own
    /// point only.
    #[inline]
    pub(crate) fn expand_many(
        self,
        mom: &[f64],
        scale: f64,
        ux: &[f64; MANY],
        uy: &[f64; MANY],
        g: usize,
        q: usize,
        out: &mut [f64; MANY],
    ) -> bool {
        let q = q.min(MAX_ORDER);
        if mom.len() < (q + 1) * (q + 2) || g == 0 {
            return false;
        }
        match self {
            Kernel::Portable => false,
            // SAFETY: `Avx2Fma` exists only once `avx2` and `fma` were detected; `mom` is long
            // enough for order `q` (checked above).
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2Fma => unsafe {
                match g.div_ceil(4) {
                    1 => avx2::expand_many::<1>(mom, scale, ux, uy, q, out),
                    2 => avx2::expand_many::<2>(mom, scale, ux, uy, q, out),
                    3 => avx2::expand_many::<3>(mom, scale, ux, uy, q, out),
                    _ => avx2::expand_many::<4>(mom, scale, ux, uy, q, out),
                }
                true
            },
            // SAFETY: `Avx512` exists only once `avx512f` was detected; `mom` is long enough
            // for order `q` (checked above).
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx512 => unsafe {
                match g.div_ceil(8) {
                    1 => avx512::expand_many::<1>(mom, scale, ux, uy, q, out),
                    _ => avx512::expand_many::<2>(mom, scale, ux, uy, q, out),
                }
                true
            },
        }
    }
}

/// Most points [`Kernel::direct_many`] takes at once.
pub(crate) const MANY: usize = 16;

impl Kernel {
    /// [`Kernel::direct`] at up to [`MANY`] points at once: `out[j]` = the sum at `ps[j]` (for
    /// `j < ps.len()`). The AVX2 kernel puts points in lanes and runs over the threats (pairs
    /// with one division, as [`Kernel::direct`], then a single last threat); if any product
    /// `x y` of any point is out of range, every point is summed by [`Kernel::direct`] instead.
    /// The portable kernel is [`Kernel::direct`] point by point.
    #[inline]
    pub(crate) fn direct_many(self, xs: &[f64], ys: &[f64], ss: &[f64], ps: &[Vec2], out: &mut [f64]) {
        let n = xs.len().min(ys.len()).min(ss.len());
        let (xs, ys, ss) = (&xs[..n], &ys[..n], &ss[..n]);
        let g = ps.len().min(out.len()).min(MANY);
        #[cfg(target_arch = "x86_64")]
        if self.has_avx2() && g > 0 {
            let mut px = [0.0f64; MANY];
            let mut py = [0.0f64; MANY];
            for l in 0..MANY {
                let p = ps[l.min(g - 1)];
                px[l] = p.x;
                py[l] = p.y;
            }
            let mut v = [0.0f64; MANY];
            // SAFETY: `Avx2Fma` exists only once `avx2` and `fma` were detected; slices of equal
            // length.
            let ok = unsafe {
                match (self, g.div_ceil(4)) {
                    // SAFETY (these two): `Avx512` exists only once `avx512f` was detected.
                    (Kernel::Avx512, 1 | 2) => avx512::direct_many::<1>(xs, ys, ss, &px, &py, &mut v),
                    (Kernel::Avx512, _) => avx512::direct_many::<2>(xs, ys, ss, &px, &py, &mut v),
                    (_, 1) => avx2::direct_many::<1>(xs, ys, ss, &px, &py, &mut v),
                    (_, 2) => avx2::direct_many::<2>(xs, ys, ss, &px, &py, &mut v),
                    (_, 3) => avx2::direct_many::<3>(xs, ys, ss, &px, &py, &mut v),
                    _ => avx2::direct_many::<4>(xs, ys, ss, &px, &py, &mut v),
                }
            };
            if ok {
                out[..g].copy_from_slice(&v[..g]);
                return;
            }
        }
        for (o, p) in out[..g].iter_mut().zip(ps) {
            *o = self.direct(xs, ys, ss, *p);
        }
    }
}

/// `d^4` of threat `k` (slices of equal length).
#[inline(always)]
fn d4(xs: &[f64], ys: &[f64], k: usize, p: Vec2) -> f64 {
    let dx = p.x - xs[k];
    let dy = p.y - ys[k];
    let d2 = dx * dx + dy * dy;
    d2 * d2
}

/// The portable kernel (slices of equal length).
fn direct_portable(xs: &[f64], ys: &[f64], ss: &[f64], p: Vec2) -> f64 {
    let n = ss.len();
    let mut acc = [0.0f64; 4];
    let mut ok = true;
    let blocks = n / 8;
    for c in 0..blocks {
        for l in 0..4 {
            let (i, j) = (8 * c + l, 8 * c + 4 + l);
            let (x, y) = (d4(xs, ys, i, p), d4(xs, ys, j, p));
            let xy = x * y;
            // False for NaN too.
            ok &= (PAIR_MIN..=PAIR_MAX).contains(&xy);
            acc[l] += (ss[i] * y + ss[j] * x) / xy;
        }
    }
    if !ok {
        return direct_plain(xs, ys, ss, p);
    }
    let mut k = 8 * blocks;
    if n - k >= 4 {
        for (l, a) in acc.iter_mut().enumerate() {
            *a += ss[k + l] / d4(xs, ys, k + l, p);
        }
        k += 4;
    }
    let mut tail = 0.0;
    for i in k..n {
        tail += ss[i] / d4(xs, ys, i, p);
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// One division per term, 4 lanes (for extreme distances; slices of equal length).
fn direct_plain(xs: &[f64], ys: &[f64], ss: &[f64], p: Vec2) -> f64 {
    let n = ss.len();
    let mut acc = [0.0f64; 4];
    let blocks = n / 4;
    for c in 0..blocks {
        for (l, a) in acc.iter_mut().enumerate() {
            let k = 4 * c + l;
            *a += ss[k] / d4(xs, ys, k, p);
        }
    }
    let mut tail = 0.0;
    for k in 4 * blocks..n {
        tail += ss[k] / d4(xs, ys, k, p);
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// `expand_many` for one vector width: the AVX2 and AVX-512 kernels are this one body with
/// their own intrinsics, so that every lane is computed alike, operation for operation (their
/// results are the same bits; the module docs' rounding bounds hold for both).
#[cfg(target_arch = "x86_64")]
macro_rules! expand_many_kernel {
    (
        $(#[$doc:meta])*
        feature: $feature:literal, lanes: $lanes:literal, nv_max: $nv_max:literal,
        $setzero:ident, $loadu:ident, $storeu:ident, $set1:ident,
        $add:ident, $sub:ident, $mul:ident, $div:ident, $fmadd:ident, $fmsub:ident, $fnmadd:ident
    ) => {
        $(#[$doc])*
        #[target_feature(enable = $feature)]
        pub(super) unsafe fn expand_many<const NV: usize>(
            mom: &[f64],
            scale: f64,
            ux: &[f64; super::MANY],
            uy: &[f64; super::MANY],
            q: usize,
            out: &mut [f64; super::MANY],
        ) {
            const N: usize = super::MAX_ORDER + 1;
            debug_assert!(q < N && mom.len() >= (q + 1) * (q + 2) && NV <= $nv_max);
            // SAFETY (whole body): lane loads/stores within the 16-double arrays (`NV <= nv_max`
            // vectors of `lanes` doubles), `mom` indices below `(q + 1) (q + 2)`; CPU features
            // by the caller.
            unsafe {
                let zero = $setzero();
                let mut ar = [[zero; NV]; N];
                let mut ai = [[zero; NV]; N];
                let mut r2 = [zero; NV];
                for v in 0..NV {
                    let x = $loadu(ux.as_ptr().add($lanes * v));
                    let y = $loadu(uy.as_ptr().add($lanes * v));
                    r2[v] = $fmadd(x, x, $mul(y, y));
                    // w = scale / u = scale conj(u) / |u|^2.
                    let k = $div($set1(scale), r2[v]);
                    let wr = $mul(k, x);
                    let wi = $sub(zero, $mul(k, y));
                    let (mut pr, mut pi) = ($set1(1.0), zero);
                    for n in 0..=q {
                        let c = $set1((n + 1) as f64);
                        ar[n][v] = $mul(c, pr);
                        ai[n][v] = $mul(c, pi);
                        let t = $fmsub(pr, wr, $mul(pi, wi));
                        pi = $fmadd(pr, wi, $mul(pi, wr));
                        pr = t;
                    }
                }
                let mut total = [zero; NV];
                let two = $set1(2.0);
                let m0 = mom.as_ptr();
                for n in 0..=q {
                    let base = n * (n + 1);
                    let mut sr = [zero; NV];
                    let mut si = [zero; NV];
                    for m in 0..n {
                        let mr = $set1(*m0.add(base + 2 * m));
                        let mi = $set1(*m0.add(base + 2 * m + 1));
                        for v in 0..NV {
                            // conj(a_m) M_nm
                            sr[v] = $fmadd(ar[m][v], mr, $fmadd(ai[m][v], mi, sr[v]));
                            si[v] = $fmadd(ar[m][v], mi, $fnmadd(ai[m][v], mr, si[v]));
                        }
                    }
                    let mnn = $set1(*m0.add(base + 2 * n));
                    for v in 0..NV {
                        let re = $fmsub(ar[n][v], sr[v], $mul(ai[n][v], si[v]));
                        let norm = $fmadd(ar[n][v], ar[n][v], $mul(ai[n][v], ai[n][v]));
                        total[v] = $add(total[v], $fmadd(two, re, $mul(norm, mnn)));
                    }
                }
                for v in 0..NV {
                    let inv_r4 = $div($set1(1.0), $mul(r2[v], r2[v]));
                    $storeu(out.as_mut_ptr().add($lanes * v), $mul(total[v], inv_r4));
                }
            }
        }
    };
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{PAIR_MAX, PAIR_MIN, direct_plain};
    use crate::geom::Vec2;
    use std::arch::x86_64::*;

    /// `d^4` of the 4 threats at `k..k + 4`: `dx = p.x - x`, `d2 = fma(dx, dx, dy * dy)`.
    #[inline(always)]
    unsafe fn d4(xs: &[f64], ys: &[f64], k: usize, px: __m256d, py: __m256d) -> __m256d {
        debug_assert!(k + 4 <= xs.len() && k + 4 <= ys.len());
        // SAFETY: the caller guarantees `k + 4 <= len` and the CPU features.
        unsafe {
            let dx = _mm256_sub_pd(px, _mm256_loadu_pd(xs.as_ptr().add(k)));
            let dy = _mm256_sub_pd(py, _mm256_loadu_pd(ys.as_ptr().add(k)));
            let d2 = _mm256_fmadd_pd(dx, dx, _mm256_mul_pd(dy, dy));
            _mm256_mul_pd(d2, d2)
        }
    }

    expand_many_kernel! {
        /// See [`super::Kernel::expand_many`]: `4 NV` points in lanes.
        ///
        /// # Safety
        /// The CPU must support `avx2` and `fma`; `q <= MAX_ORDER`, `mom.len() >= (q+1)(q+2)`,
        /// `NV <= 4`.
        feature: "avx2,fma", lanes: 4, nv_max: 4,
        _mm256_setzero_pd, _mm256_loadu_pd, _mm256_storeu_pd, _mm256_set1_pd,
        _mm256_add_pd, _mm256_sub_pd, _mm256_mul_pd, _mm256_div_pd, _mm256_fmadd_pd, _mm256_fmsub_pd, _mm256_fnmadd_pd
    }

    /// See [`super::Kernel::direct_many`]: `4 NV` points in lanes; false (and `out` unusable)
    /// if some product is out of range.
    ///
    /// # Safety
    /// The CPU must support `avx2` and `fma`; `xs`, `ys`, `ss` of equal length.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn direct_many<const NV: usize>(
        xs: &[f64],
        ys: &[f64],
        ss: &[f64],
        px: &[f64; super::MANY],
        py: &[f64; super::MANY],
        out: &mut [f64; super::MANY],
    ) -> bool {
        let n = ss.len();
        debug_assert!(xs.len() == n && ys.len() == n && NV <= 4);
        // SAFETY (whole body): threat indices below `n`, lane loads/stores within the 16-double
        // arrays (`NV <= 4`); CPU features by the caller.
        unsafe {
            let mut pxv = [_mm256_setzero_pd(); NV];
            let mut pyv = [_mm256_setzero_pd(); NV];
            for v in 0..NV {
                pxv[v] = _mm256_loadu_pd(px.as_ptr().add(4 * v));
                pyv[v] = _mm256_loadu_pd(py.as_ptr().add(4 * v));
            }
            let lo = _mm256_set1_pd(PAIR_MIN);
            let hi = _mm256_set1_pd(PAIR_MAX);
            let mut ok = _mm256_castsi256_pd(_mm256_set1_epi64x(-1));
            let mut acc = [_mm256_setzero_pd(); NV];
            let d4 = |x: __m256d, y: __m256d, v: usize| {
                let dx = _mm256_sub_pd(pxv[v], x);
                let dy = _mm256_sub_pd(pyv[v], y);
                let d2 = _mm256_fmadd_pd(dx, dx, _mm256_mul_pd(dy, dy));
                _mm256_mul_pd(d2, d2)
            };
            for c in 0..n / 2 {
                let (i, j) = (2 * c, 2 * c + 1);
                let (xi, yi, si) = (_mm256_set1_pd(xs[i]), _mm256_set1_pd(ys[i]), _mm256_set1_pd(ss[i]));
                let (xj, yj, sj) = (_mm256_set1_pd(xs[j]), _mm256_set1_pd(ys[j]), _mm256_set1_pd(ss[j]));
                for v in 0..NV {
                    let x = d4(xi, yi, v);
                    let y = d4(xj, yj, v);
                    let xy = _mm256_mul_pd(x, y);
                    let in_range =
                        _mm256_and_pd(_mm256_cmp_pd::<_CMP_GE_OQ>(xy, lo), _mm256_cmp_pd::<_CMP_LE_OQ>(xy, hi));
                    ok = _mm256_and_pd(ok, in_range);
                    let num = _mm256_fmadd_pd(si, y, _mm256_mul_pd(sj, x));
                    acc[v] = _mm256_add_pd(acc[v], _mm256_div_pd(num, xy));
                }
            }
            if _mm256_movemask_pd(ok) != 0b1111 {
                return false;
            }
            if n % 2 == 1 {
                let k = n - 1;
                let (xk, yk, sk) = (_mm256_set1_pd(xs[k]), _mm256_set1_pd(ys[k]), _mm256_set1_pd(ss[k]));
                for v in 0..NV {
                    acc[v] = _mm256_add_pd(acc[v], _mm256_div_pd(sk, d4(xk, yk, v)));
                }
            }
            for v in 0..NV {
                _mm256_storeu_pd(out.as_mut_ptr().add(4 * v), acc[v]);
            }
            true
        }
    }

    /// Sum of the 4 lanes in a fixed order: `(l0 + l1) + (l2 + l3)`.
    #[inline(always)]
    unsafe fn hsum(v: __m256d) -> f64 {
        let mut a = [0.0f64; 4];
        // SAFETY: `a` holds 4 doubles.
        unsafe { _mm256_storeu_pd(a.as_mut_ptr(), v) };
        (a[0] + a[1]) + (a[2] + a[3])
    }

    /// The AVX2 + FMA kernel (slices of equal length).
    ///
    /// # Safety
    /// The CPU must support `avx2` and `fma`.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn direct(xs: &[f64], ys: &[f64], ss: &[f64], p: Vec2) -> f64 {
        let n = ss.len();
        debug_assert!(xs.len() == n && ys.len() == n);
        let px = _mm256_set1_pd(p.x);
        let py = _mm256_set1_pd(p.y);
        let lo = _mm256_set1_pd(PAIR_MIN);
        let hi = _mm256_set1_pd(PAIR_MAX);
        let mut acc = _mm256_setzero_pd();
        let mut ok = _mm256_castsi256_pd(_mm256_set1_epi64x(-1));
        let blocks = n / 8;
        for c in 0..blocks {
            let (i, j) = (8 * c, 8 * c + 4);
            // SAFETY: `j + 4 <= n`; CPU features by the caller.
            unsafe {
                let x = d4(xs, ys, i, px, py);
                let y = d4(xs, ys, j, px, py);
                let xy = _mm256_mul_pd(x, y);
                // Ordered comparisons: NaN fails both.
                let in_range = _mm256_and_pd(_mm256_cmp_pd::<_CMP_GE_OQ>(xy, lo), _mm256_cmp_pd::<_CMP_LE_OQ>(xy, hi));
                ok = _mm256_and_pd(ok, in_range);
                let si = _mm256_loadu_pd(ss.as_ptr().add(i));
                let sj = _mm256_loadu_pd(ss.as_ptr().add(j));
                let num = _mm256_fmadd_pd(si, y, _mm256_mul_pd(sj, x));
                acc = _mm256_add_pd(acc, _mm256_div_pd(num, xy));
            }
        }
        if blocks > 0 && _mm256_movemask_pd(ok) != 0b1111 {
            return direct_plain(xs, ys, ss, p);
        }
        let mut k = 8 * blocks;
        if n - k >= 4 {
            // SAFETY: `k + 4 <= n`.
            unsafe {
                let x = d4(xs, ys, k, px, py);
                let s = _mm256_loadu_pd(ss.as_ptr().add(k));
                acc = _mm256_add_pd(acc, _mm256_div_pd(s, x));
            }
            k += 4;
        }
        let mut tail = 0.0;
        for i in k..n {
            let dx = p.x - xs[i];
            let dy = p.y - ys[i];
            let d2 = dx.mul_add(dx, dy * dy);
            tail += ss[i] / (d2 * d2);
        }
        // SAFETY: CPU features by the caller.
        unsafe { hsum(acc) + tail }
    }
}

/// The 8-lane group kernels. The expansion is the AVX2 one lane for lane (the same operations in
/// the same order, so the same bits); the direct sum replaces each pair's division by a
/// reciprocal: `rcp14` (relative error at most `2^-14`) refined by two Newton steps
/// `r <- r + r (1 - x r)` (each an FMA pair), so `r` is within `eps^2 + (1 + eps) u` of `1 / x`
/// after each step (`eps` the error before it): `2^-28` after the first, below `1.13 u` after the
/// second. The term `num / x` becomes `fma(num, r, acc)`: no rounding of its own beyond `r`'s,
/// against one of the quotient. A pair therefore stays within the `4 u` per term beyond `d^4`
/// that the module docs of [`crate::field`] allow ("Direct sums"), and the kernel's result within
/// `(m + 13) u` of the real sum. Divisions run at 4 lanes per 8 cycles on this generation of
/// CPUs whatever the vector width; the reciprocal runs on the FMA ports at 8 lanes per cycle.
#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::{MANY, PAIR_MAX, PAIR_MIN};
    use std::arch::x86_64::*;

    /// `1 / x` for `x` a normal number (see the module docs).
    ///
    /// # Safety
    /// The CPU must support `avx512f`.
    #[inline(always)]
    unsafe fn recip(x: __m512d) -> __m512d {
        // SAFETY: CPU features by the caller.
        unsafe {
            let one = _mm512_set1_pd(1.0);
            let r = _mm512_rcp14_pd(x);
            let r = _mm512_fmadd_pd(r, _mm512_fnmadd_pd(x, r, one), r);
            _mm512_fmadd_pd(r, _mm512_fnmadd_pd(x, r, one), r)
        }
    }

    /// See [`super::Kernel::direct_many`]: `8 NV` points in lanes; false (and `out` unusable)
    /// if some product is out of range.
    ///
    /// # Safety
    /// The CPU must support `avx512f`; `xs`, `ys`, `ss` of equal length; `NV <= 2`.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn direct_many<const NV: usize>(
        xs: &[f64],
        ys: &[f64],
        ss: &[f64],
        px: &[f64; MANY],
        py: &[f64; MANY],
        out: &mut [f64; MANY],
    ) -> bool {
        let n = ss.len();
        debug_assert!(xs.len() == n && ys.len() == n && NV <= 2);
        // SAFETY (whole body): threat indices below `n`, lane loads/stores within the 16-double
        // arrays (`NV <= 2`); CPU features by the caller.
        unsafe {
            let mut pxv = [_mm512_setzero_pd(); NV];
            let mut pyv = [_mm512_setzero_pd(); NV];
            for v in 0..NV {
                pxv[v] = _mm512_loadu_pd(px.as_ptr().add(8 * v));
                pyv[v] = _mm512_loadu_pd(py.as_ptr().add(8 * v));
            }
            let lo = _mm512_set1_pd(PAIR_MIN);
            let hi = _mm512_set1_pd(PAIR_MAX);
            let mut ok: __mmask8 = 0xff;
            let mut acc = [_mm512_setzero_pd(); NV];
            let d4 = |x: __m512d, y: __m512d, v: usize| {
                let dx = _mm512_sub_pd(pxv[v], x);
                let dy = _mm512_sub_pd(pyv[v], y);
                let d2 = _mm512_fmadd_pd(dx, dx, _mm512_mul_pd(dy, dy));
                _mm512_mul_pd(d2, d2)
            };
            for c in 0..n / 2 {
                let (i, j) = (2 * c, 2 * c + 1);
                let (xi, yi, si) = (_mm512_set1_pd(xs[i]), _mm512_set1_pd(ys[i]), _mm512_set1_pd(ss[i]));
                let (xj, yj, sj) = (_mm512_set1_pd(xs[j]), _mm512_set1_pd(ys[j]), _mm512_set1_pd(ss[j]));
                for v in 0..NV {
                    let x = d4(xi, yi, v);
                    let y = d4(xj, yj, v);
                    let xy = _mm512_mul_pd(x, y);
                    // Ordered comparisons: NaN fails both.
                    ok &= _mm512_cmp_pd_mask::<_CMP_GE_OQ>(xy, lo) & _mm512_cmp_pd_mask::<_CMP_LE_OQ>(xy, hi);
                    let num = _mm512_fmadd_pd(si, y, _mm512_mul_pd(sj, x));
                    acc[v] = _mm512_fmadd_pd(num, recip(xy), acc[v]);
                }
            }
            if ok != 0xff {
                return false;
            }
            if n % 2 == 1 {
                let k = n - 1;
                let (xk, yk, sk) = (_mm512_set1_pd(xs[k]), _mm512_set1_pd(ys[k]), _mm512_set1_pd(ss[k]));
                for v in 0..NV {
                    acc[v] = _mm512_add_pd(acc[v], _mm512_div_pd(sk, d4(xk, yk, v)));
                }
            }
            for v in 0..NV {
                _mm512_storeu_pd(out.as_mut_ptr().add(8 * v), acc[v]);
            }
            true
        }
    }

    expand_many_kernel! {
        /// See [`super::Kernel::expand_many`]: `8 NV` points in lanes, each lane computed as the
        /// AVX2 kernel computes it (the same body, [`expand_many_kernel`]).
        ///
        /// # Safety
        /// The CPU must support `avx512f`; `q <= MAX_ORDER`, `mom.len() >= (q+1)(q+2)`, `NV <= 2`.
        feature: "avx512f", lanes: 8, nv_max: 2,
        _mm512_setzero_pd, _mm512_loadu_pd, _mm512_storeu_pd, _mm512_set1_pd,
        _mm512_add_pd, _mm512_sub_pd, _mm512_mul_pd, _mm512_div_pd, _mm512_fmadd_pd, _mm512_fmsub_pd, _mm512_fnmadd_pd
    }
}
