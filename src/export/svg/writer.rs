//! A tiny SVG writer: elements appended to one `String`, numbers printed with fixed precision
//! (so the same figure gives the same bytes), text escaped. Plus [`well_formed`], the minimal
//! XML tag-balance check the tests run on every figure.

use std::fmt::Write;

/// Decimals of coordinates in the figures (px): 0.1 px is below what a screen or a printer shows.
pub const COORD_DECIMALS: usize = 1;

/// Append `x` with `decimals` decimals, trailing zeros and a negative zero removed.
///
/// The bytes are those of `format!("{:.*}", decimals, x)` trimmed so; most numbers take a fast
/// integer path ([`push_num_fast`]) that provably rounds as the formatter does, the rest (near a
/// rounding tie, huge, or more than [`FAST_DECIMALS_MAX`] decimals) go through the formatter.
pub fn push_num(out: &mut String, x: f64, decimals: usize) {
    let x = if x.is_finite() { x } else { 0.0 };
    if push_num_fast(out, x, decimals) {
        return;
    }
    push_num_fmt(out, x, decimals);
}

/// [`push_num`] through the standard formatter: the reference.
fn push_num_fmt(out: &mut String, x: f64, decimals: usize) {
    let start = out.len();
    let _ = write!(out, "{:.*}", decimals, x);
    if out[start..].contains('.') {
        while out.ends_with('0') {
            out.pop();
        }
        if out.ends_with('.') {
            out.pop();
        }
    }
    if &out[start..] == "-0" {
        out.truncate(start);
        out.push('0');
    }
}

/// Most decimals of the fast path (10^this times a coordinate stays far inside 2^52).
pub const FAST_DECIMALS_MAX: usize = 6;
/// Largest scaled magnitude `|x| 10^decimals` of the fast path (below 2^52, so every integer
/// near it is exact and its rounding error bound below holds).
const FAST_SCALED_MAX: f64 = 4.0e15;

/// [`push_num`] by integers, when that is provably the formatter's answer; `false` (nothing
/// written) otherwise. The formatter rounds the exact value `X = x 10^d` to the nearest integer
/// `n` (then prints `n` with `d` decimals). `y = fl(x 10^d)` (`10^d` exact for `d <= 22`) is
/// within `|y| 2^-53` of `X`, so if `|y - round(y)| <= 0.5 - |y| 2^-51` then
/// `|X - round(y)| < 0.5`: `n = round(y)`, with no tie to decide.
fn push_num_fast(out: &mut String, x: f64, decimals: usize) -> bool {
    // One copy per decimals, so that the divisions by `10^decimals` are by a constant.
    match decimals {
        0 => push_num_fast_d::<0>(out, x),
        1 => push_num_fast_d::<1>(out, x),
        2 => push_num_fast_d::<2>(out, x),
        3 => push_num_fast_d::<3>(out, x),
        4 => push_num_fast_d::<4>(out, x),
        5 => push_num_fast_d::<5>(out, x),
        6 => push_num_fast_d::<6>(out, x),
        _ => false,
    }
}

/// [`push_num_fast`] with `D` decimals (at most [`FAST_DECIMALS_MAX`]).
#[inline(always)]
fn push_num_fast_d<const D: usize>(out: &mut String, x: f64) -> bool {
    let decimals = D;
    let y = x * POW10[decimals];
    let a = y.abs();
    if !(a < FAST_SCALED_MAX) {
        return false;
    }
    // `round(a)`: `a + 0.5` is exact below 2^52, so its truncation is `floor(a + 0.5)`, the
    // nearest integer (a tie cannot reach here).
    // Through i64 (`a` < 2^52): single conversion instructions both ways, where u64's take a
    // branchy sequence.
    let m = (a + 0.5) as i64;
    if (a - m as f64).abs() > 0.5 - a * f64::EPSILON * 2.0 - f64::MIN_POSITIVE {
        return false;
    }
    let m = m as u64;
    if m == 0 {
        out.push('0');
        return true;
    }
    // Digits from the last: the fraction without its trailing zeros, the point, the integer
    // part, the sign; pushed at once.
    let mut buf = [0u8; 24];
    let mut i = buf.len();
    let p = POW10_U64[decimals];
    let (mut int, mut frac) = (m / p, m % p);
    if frac != 0 {
        let mut width = decimals;
        while frac % 10 == 0 {
            frac /= 10;
            width -= 1;
        }
        for _ in 0..width {
            i -= 1;
            buf[i] = b'0' + (frac % 10) as u8;
            frac /= 10;
        }
        i -= 1;
        buf[i] = b'.';
    }
    loop {
        i -= 1;
        buf[i] = b'0' + (int % 10) as u8;
        int /= 10;
        if int == 0 {
            break;
        }
    }
    if y < 0.0 {
        i -= 1;
        buf[i] = b'-';
    }
    // SAFETY: `buf[i..]` holds ASCII digits, `.` and `-` only, so `out` stays valid UTF-8.
    // (One copy, where a checked `push_str(from_utf8(..))` or a push per char cost a third of
    // the figures' rendering at 20,000 threats.)
    unsafe { out.as_mut_vec() }.extend_from_slice(&buf[i..]);
    true
}

/// `10^d` for the fast path's decimals (exact).
const POW10: [f64; FAST_DECIMALS_MAX + 1] = [1.0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6];
/// The same as integers.
const POW10_U64: [u64; FAST_DECIMALS_MAX + 1] = [1, 10, 100, 1_000, 10_000, 100_000, 1_000_000];

/// `x` as [`push_num`] prints it.
pub fn num(x: f64, decimals: usize) -> String {
    let mut s = String::new();
    push_num(&mut s, x, decimals);
    s
}

/// Append `s` with the five XML special characters escaped.
pub fn push_escaped(out: &mut String, s: &str) {
    for c in s.chars() {
        match c {
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '&' => out.push_str("&amp;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
}

/// Path data (`d` attribute) in page coordinates (px).
#[derive(Clone, Debug, Default)]
pub struct PathData {
    d: String,
}

impl PathData {
    /// Empty.
    pub fn new() -> Self {
        PathData::default()
    }

    fn pair(&mut self, (x, y): (f64, f64)) {
        push_num(&mut self.d, x, COORD_DECIMALS);
        self.d.push(' ');
        push_num(&mut self.d, y, COORD_DECIMALS);
    }

    /// `M x y`.
    pub fn move_to(&mut self, p: (f64, f64)) {
        self.d.push('M');
        self.pair(p);
    }

    /// `L x y`.
    pub fn line_to(&mut self, p: (f64, f64)) {
        self.d.push('L');
        self.pair(p);
    }

    /// `A r r 0 large sweep x y`: a circular arc of radius `r` (px).
    pub fn arc_to(&mut self, r: f64, large: bool, sweep: bool, p: (f64, f64)) {
        self.d.push('A');
        push_num(&mut self.d, r, 2);
        self.d.push(' ');
        push_num(&mut self.d, r, 2);
        self.d.push_str(" 0 ");
        self.d.push(if large { '1' } else { '0' });
        self.d.push(' ');
        self.d.push(if sweep { '1' } else { '0' });
        self.d.push(' ');
        self.pair(p);
    }

    /// A segment `a`–`b` as its own subpath.
    pub fn segment(&mut self, a: (f64, f64), b: (f64, f64)) {
        self.move_to(a);
        self.line_to(b);
    }

    /// A zero-length subpath: a dot when stroked with round caps.
    pub fn dot(&mut self, p: (f64, f64)) {
        self.move_to(p);
        self.d.push_str("h0");
    }

    /// A closed polygon subpath.
    pub fn polygon(&mut self, pts: &[(f64, f64)]) {
        for (i, &p) in pts.iter().enumerate() {
            if i == 0 { self.move_to(p) } else { self.line_to(p) }
        }
        if !pts.is_empty() {
            self.d.push('Z');
        }
    }

    /// An axis-aligned rectangle subpath: `M x y h w v h h -w Z`.
    pub fn rect(&mut self, x: f64, y: f64, w: f64, h: f64) {
        self.move_to((x, y));
        for (c, v) in [('h', w), ('v', h), ('h', -w)] {
            self.d.push(c);
            push_num(&mut self.d, v, COORD_DECIMALS);
        }
        self.d.push('Z');
    }

    /// A small `×` of half-size `h` (px) centred on `p`.
    pub fn cross(&mut self, (x, y): (f64, f64), h: f64) {
        self.segment((x - h, y - h), (x + h, y + h));
        self.segment((x - h, y + h), (x + h, y - h));
    }

    /// Whether nothing was added.
    pub fn is_empty(&self) -> bool {
        self.d.is_empty()
    }

    /// The `d` string.
    pub fn as_str(&self) -> &str {
        &self.d
    }
}

/// An SVG document being written.
#[derive(Debug)]
pub struct Svg {
    out: String,
    depth: usize,
}

impl Svg {
    /// Open a document of `width` × `height` px, with a `<style>` sheet.
    pub fn new(width: f64, height: f64, style: &str) -> Svg {
        let mut out = String::with_capacity(16 * 1024);
        out.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
        let (w, h) = (num(width, 0), num(height, 0));
        let _ = writeln!(
            out,
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" \
             font-family=\"Helvetica, Arial, sans-serif\">"
        );
        out.push_str("<style>");
        out.push_str(style);
        out.push_str("</style>\n");
        let mut s = Svg { out, depth: 1 };
        s.rect(0.0, 0.0, width, height, "bg");
        s
    }

    /// Append raw markup (already well formed and escaped).
    pub fn raw(&mut self, s: &str) {
        self.out.push_str(s);
    }

    /// `<g …>` with the given raw attributes.
    pub fn open_group(&mut self, attrs: &str) {
        self.out.push_str("<g");
        if !attrs.is_empty() {
            self.out.push(' ');
            self.out.push_str(attrs);
        }
        self.out.push_str(">\n");
        self.depth += 1;
    }

    /// `</g>`.
    pub fn close_group(&mut self) {
        debug_assert!(self.depth > 1);
        self.depth -= 1;
        self.out.push_str("</g>\n");
    }

    /// `<!-- note -->` (the note must not contain `--`).
    pub fn comment(&mut self, note: &str) {
        self.out.push_str("<!-- ");
        self.out.push_str(&note.replace("--", "- -"));
        self.out.push_str(" -->\n");
    }

    fn num(&mut self, x: f64) {
        push_num(&mut self.out, x, COORD_DECIMALS);
    }

    fn attr_num(&mut self, name: &str, x: f64) {
        self.out.push(' ');
        self.out.push_str(name);
        self.out.push_str("=\"");
        self.num(x);
        self.out.push('"');
    }

    fn class(&mut self, class: &str) {
        if !class.is_empty() {
            self.out.push_str(" class=\"");
            self.out.push_str(class);
            self.out.push('"');
        }
    }

    /// ` class="…"` (when not empty), then a raw attribute string `extra` (when not empty).
    fn class_and(&mut self, class: &str, extra: &str) {
        self.class(class);
        if !extra.is_empty() {
            self.out.push(' ');
            self.out.push_str(extra);
        }
    }

    /// `<rect>`.
    pub fn rect(&mut self, x: f64, y: f64, w: f64, h: f64, class: &str) {
        self.rect_styled(x, y, w, h, class, "");
    }

    /// `<rect>` with a raw `style`/attribute string.
    pub fn rect_styled(&mut self, x: f64, y: f64, w: f64, h: f64, class: &str, extra: &str) {
        self.out.push_str("<rect");
        self.attr_num("x", x);
        self.attr_num("y", y);
        self.attr_num("width", w);
        self.attr_num("height", h);
        self.class_and(class, extra);
        self.out.push_str("/>\n");
    }

    /// `<circle>`.
    pub fn circle(&mut self, (cx, cy): (f64, f64), r: f64, class: &str) {
        self.out.push_str("<circle");
        self.attr_num("cx", cx);
        self.attr_num("cy", cy);
        self.attr_num("r", r);
        self.class(class);
        self.out.push_str("/>\n");
    }

    /// `<polygon>` with an optional raw attribute string (e.g. `fill="#…"`).
    pub fn polygon(&mut self, pts: &[(f64, f64)], class: &str, extra: &str) {
        self.out.push_str("<polygon points=\"");
        for (i, &(x, y)) in pts.iter().enumerate() {
            if i > 0 {
                self.out.push(' ');
            }
            self.num(x);
            self.out.push(',');
            self.num(y);
        }
        self.out.push('"');
        self.class_and(class, extra);
        self.out.push_str("/>\n");
    }

    /// `<line>`.
    pub fn line(&mut self, a: (f64, f64), b: (f64, f64), class: &str) {
        self.out.push_str("<line");
        self.attr_num("x1", a.0);
        self.attr_num("y1", a.1);
        self.attr_num("x2", b.0);
        self.attr_num("y2", b.1);
        self.class(class);
        self.out.push_str("/>\n");
    }

    /// `<path>` (nothing when `d` is empty), with an optional raw attribute string.
    pub fn path(&mut self, d: &PathData, class: &str, extra: &str) {
        if d.is_empty() {
            return;
        }
        self.out.push_str("<path d=\"");
        self.out.push_str(d.as_str());
        self.out.push('"');
        self.class_and(class, extra);
        self.out.push_str("/>\n");
    }

    /// `<text>` at `(x, y)` (baseline), escaped, with an optional raw attribute string
    /// (`text-anchor`, `transform`).
    pub fn text(&mut self, (x, y): (f64, f64), s: &str, class: &str, extra: &str) {
        self.out.push_str("<text");
        self.attr_num("x", x);
        self.attr_num("y", y);
        self.class_and(class, extra);
        self.out.push('>');
        push_escaped(&mut self.out, s);
        self.out.push_str("</text>\n");
    }

    /// Close the document and return it.
    pub fn finish(mut self) -> String {
        debug_assert_eq!(self.depth, 1, "unbalanced groups");
        while self.depth > 1 {
            self.close_group();
        }
        self.out.push_str("</svg>\n");
        self.out
    }
}

/// A minimal well-formedness check of an XML document as this writer produces it: one root
/// element, balanced and properly nested tags, quoted attribute values, no raw `<` or stray `&`
/// in text or attributes. Returns the number of elements, or what is wrong and where (byte
/// offset).
pub fn well_formed(doc: &str) -> Result<usize, String> {
    let b = doc.as_bytes();
    let mut i = 0;
    let mut stack: Vec<&str> = Vec::new();
    let mut elements = 0usize;
    let mut roots = 0usize;
    let check_entities = |s: &str, at: usize| -> Result<(), String> {
        let mut rest = s;
        let mut off = at;
        while let Some(k) = rest.find('&') {
            let tail = &rest[k..];
            let ok = ["&lt;", "&gt;", "&amp;", "&quot;", "&apos;"].iter().any(|e| tail.starts_with(e))
                || (tail.starts_with("&#") && tail.find(';').is_some_and(|e| e > 2));
            if !ok {
                return Err(format!("stray '&' at byte {}", off + k));
            }
            rest = &rest[k + 1..];
            off += k + 1;
        }
        Ok(())
    };
    while i < b.len() {
        if b[i] != b'<' {
            let next = doc[i..].find('<').map_or(b.len(), |k| i + k);
            let text = &doc[i..next];
            if stack.is_empty() && !text.trim().is_empty() {
                return Err(format!("text outside the root element at byte {i}"));
            }
            if text.contains('>') {
                return Err(format!("raw '>' in text at byte {i}"));
            }
            check_entities(text, i)?;
            i = next;
            continue;
        }
        let rest = &doc[i..];
        if rest.starts_with("<?") {
            let end = rest.find("?>").ok_or(format!("unterminated <? at byte {i}"))?;
            i += end + 2;
        } else if rest.starts_with("<!--") {
            let end = rest.find("-->").ok_or(format!("unterminated comment at byte {i}"))?;
            if rest[4..end].contains("--") {
                return Err(format!("'--' inside a comment at byte {i}"));
            }
            i += end + 3;
        } else if let Some(r) = rest.strip_prefix("</") {
            let end = r.find('>').ok_or(format!("unterminated end tag at byte {i}"))?;
            let name = r[..end].trim();
            match stack.pop() {
                Some(open) if open == name => {}
                Some(open) => return Err(format!("</{name}> closes <{open}> at byte {i}")),
                None => return Err(format!("</{name}> without an open element at byte {i}")),
            }
            i += end + 3;
        } else {
            // A start or empty-element tag: name, then attributes name="value".
            let mut k = i + 1;
            let name_end = doc[k..]
                .find(|c: char| c.is_whitespace() || c == '>' || c == '/')
                .map_or(b.len(), |e| k + e);
            let name = &doc[k..name_end];
            if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || "-_:.".contains(c)) {
                return Err(format!("bad element name {name:?} at byte {i}"));
            }
            k = name_end;
            let empty;
            loop {
                while k < b.len() && (b[k] as char).is_whitespace() {
                    k += 1;
                }
                if k >= b.len() {
                    return Err(format!("unterminated tag <{name} at byte {i}"));
                }
                if b[k] == b'>' {
                    empty = false;
                    k += 1;
                    break;
                }
                if doc[k..].starts_with("/>") {
                    empty = true;
                    k += 2;
                    break;
                }
                let eq = doc[k..].find('=').ok_or(format!("attribute without value in <{name} at byte {k}"))? + k;
                let aname = doc[k..eq].trim();
                if aname.is_empty() || !aname.chars().all(|c| c.is_ascii_alphanumeric() || "-_:.".contains(c)) {
                    return Err(format!("bad attribute name {aname:?} in <{name} at byte {k}"));
                }
                let q = eq + 1;
                if q >= b.len() || (b[q] != b'"' && b[q] != b'\'') {
                    return Err(format!("unquoted attribute {aname} in <{name} at byte {q}"));
                }
                let close = doc[q + 1..].find(b[q] as char).ok_or(format!("unterminated attribute at byte {q}"))?
                    + q
                    + 1;
                let value = &doc[q + 1..close];
                if value.contains('<') {
                    return Err(format!("'<' in attribute {aname} at byte {q}"));
                }
                check_entities(value, q + 1)?;
                k = close + 1;
            }
            if stack.is_empty() {
                roots += 1;
            }
            elements += 1;
            if !empty {
                stack.push(name);
            }
            i = k;
        }
    }
    if let Some(open) = stack.last() {
        return Err(format!("<{open}> is never closed"));
    }
    if roots != 1 {
        return Err(format!("{roots} root elements (expected 1)"));
    }
    Ok(elements)
}

#[cfg(test)]
mod tests {
    use super::*;

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig { cases: 20_000, rng_seed: proptest::test_runner::RngSeed::Fixed(9), ..Default::default() })]
        /// The fast path writes the formatter's bytes: random magnitudes, and values at and next
        /// to rounding ties of every decimal count.
        #[test]
        fn fast_numbers_equal_the_formatter(m in -1.0e7f64..1.0e7, k in -6i32..6, d in 0usize..9, tie in 0i64..2_000_000, nudge in -3i64..=3) {
            let cases = [m, m * 10f64.powi(k), (tie as f64 + 0.5) / 10f64.powi(d as i32), f64::from_bits(((tie as f64 + 0.5) / 10f64.powi(d as i32)).to_bits().wrapping_add_signed(nudge))];
            for x in cases {
                let (mut fast, mut reference) = (String::new(), String::new());
                push_num(&mut fast, x, d);
                push_num_fmt(&mut reference, if x.is_finite() { x } else { 0.0 }, d);
                proptest::prop_assert_eq!(&fast, &reference, "x = {:e}, {} decimals", x, d);
            }
        }
    }

    #[test]
    fn numbers_are_short_and_have_no_negative_zero() {
        assert_eq!(num(1.0, 1), "1");
        assert_eq!(num(1.25, 2), "1.25");
        assert_eq!(num(-0.04, 1), "0");
        assert_eq!(num(12.34, 1), "12.3");
        assert_eq!(num(f64::NAN, 1), "0");
    }

    #[test]
    fn checker_accepts_the_writer_and_rejects_broken_documents() {
        let mut s = Svg::new(100.0, 50.0, ".a{fill:red}");
        s.open_group("class=\"g\"");
        s.text((1.0, 2.0), "a < b & \"c\"", "a", "");
        let mut d = PathData::new();
        d.move_to((0.0, 0.0));
        d.arc_to(5.0, false, true, (10.0, 0.0));
        s.path(&d, "a", "");
        s.comment("x -- y");
        s.close_group();
        let doc = s.finish();
        assert!(well_formed(&doc).is_ok(), "{doc}");
        assert!(well_formed("<a><b></a>").is_err());
        assert!(well_formed("<a x=1/>").is_err());
        assert!(well_formed("<a>&</a>").is_err());
        assert!(well_formed("<a/><b/>").is_err());
        assert!(well_formed("<a>").is_err());
        assert_eq!(well_formed("<a><b/>t&amp;</a>"), Ok(2));
    }
}
