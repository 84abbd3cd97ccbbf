//! A large TOML scenario parsed in pieces, in parallel.
//!
//! The `toml` crate parses about 8 MB/s here: a 20,000-threat scenario (1.1 MB) took 140 ms,
//! a third of planning it. Nearly all of such a file is `[[threat]]` tables, so the text is cut
//! at lines that are exactly `[[threat]]`: the **head** before the first of them, and pieces of
//! about equal size after it, each starting with such a line. The pieces are parsed into
//! [`RawScenario`]s at once (rayon) and joined. A piece that holds only threat tables in the
//! plain layout uavcoop itself writes is read by a small line reader ([`plain_threats`]) instead
//! of the TOML parser: 1.1 MB then reads in about 9 ms instead of 50.
//!
//! # Why the join is the whole file's parse
//!
//! The answer is used only when every piece parses and the join below has no conflict;
//! otherwise the caller parses the whole text as one (and so reports exactly what it always did).
//!
//! - *Each cut is at the top level of the document.* A piece before a cut that parses on its
//!   own is a complete document, so it ends outside every string, array and inline table: the
//!   whole text's parser is in that same state at the cut. A cut inside a multi-line string or
//!   array leaves the piece before it unterminated, and it fails.
//! - *A piece means the same alone as in place.* Each piece after the head starts with a table
//!   header, so the table open at the end of the previous piece does not reach into it; a
//!   `[threat.x]` in a piece belongs to the piece's own last threat, as it does in place.
//! - *Conflicts between pieces.* Two pieces can only interact through the same top-level key.
//!   After the head, a top-level key comes only from a header (a bare `key =` line belongs to
//!   the table above it). So in the pieces after the head, an array field is an array of tables,
//!   and the whole file appends their entries in order, as the join does. Any other top-level
//!   key given in two places (a table defined twice, or an array given in the head and extended
//!   after it, which the whole-file parse may refuse) makes the join give up.

use super::RawScenario;
use rayon::prelude::*;
use serde::Deserialize;

/// Files shorter than this (bytes) are parsed as one.
pub const MIN_BYTES: usize = 256 << 10;

/// The header line the text is cut at.
const CUT: &str = "[[threat]]";

/// `text` parsed in about `pieces` pieces after its head, if every piece parses and they join
/// without conflict (see the module documentation); `None` tells the caller to parse it whole.
pub fn parse(text: &str, pieces: usize) -> Option<RawScenario> {
    let mut bounds = cuts(text, pieces.max(1));
    let first = *bounds.first()?;
    bounds.push(text.len());
    let head = &text[..first];
    let (head, rest) = rayon::join(
        || -> Option<(Vec<String>, RawScenario)> {
            let table: toml::Table = toml::from_str(head).ok()?;
            let keys = table.keys().cloned().collect();
            let raw = RawScenario::deserialize(toml::Value::Table(table)).ok()?;
            Some((keys, raw))
        },
        || -> Option<Vec<RawScenario>> {
            bounds
                .par_windows(2)
                .map(|w| {
                    let piece = &text[w[0]..w[1]];
                    plain_threats(piece).or_else(|| toml::from_str::<RawScenario>(piece).ok())
                })
                .collect()
        },
    );
    let ((head_keys, mut raw), rest) = (head?, rest?);
    for piece in rest {
        join(&mut raw, &head_keys, piece)?;
    }
    Some(raw)
}

/// Byte offsets of the cuts: the first line that is exactly [`CUT`], then about every
/// `len / pieces` bytes the next such line. Empty when the text has none.
fn cuts(text: &str, pieces: usize) -> Vec<usize> {
    let is_cut = |at: usize| {
        text[at..].strip_prefix(CUT).is_some_and(|r| r.is_empty() || r.starts_with('\n') || r.starts_with("\r\n"))
    };
    // The first cut line at or after `from` (a line start).
    let next = |from: usize| -> Option<usize> {
        let mut at = from;
        loop {
            if at >= text.len() {
                return None;
            }
            if is_cut(at) {
                return Some(at);
            }
            at += text[at..].find('\n')? + 1;
        }
    };
    let Some(first) = next(0) else { return Vec::new() };
    let mut cuts = vec![first];
    let step = (text.len() - first) / pieces;
    for k in 1..pieces {
        // From the line after the one holding the goal ('\n' is one byte: the next is a line
        // start and a char boundary).
        let goal = first + k * step;
        let Some(nl) = text.as_bytes()[goal..].iter().position(|&b| b == b'\n') else { break };
        match next(goal + nl + 1) {
            Some(c) if c > *cuts.last().expect("non-empty") => cuts.push(c),
            Some(_) => {}
            None => break,
        }
    }
    cuts
}

/// A piece that holds only threat tables in the plain layout uavcoop writes, read without the
/// TOML parser (which is most of the time of reading a large scenario): lines `[[threat]]`,
/// `position = [X, Y]`, `strength = S` (each key at most once per table) and empty lines, with
/// numbers in the form `-?(0|[1-9][0-9]*)(.[0-9]+)?([eE][+-]?[0-9]+)?`. Anything else, even valid
/// TOML (comments, other spacing, underscores, `inf`), gives `None`, and the piece goes to the
/// TOML parser. Every accepted piece is valid TOML whose parse is this value: integers are at
/// most 18 digits (within `i64`, as TOML requires), and both `i64 as f64` and `f64::from_str`
/// round the same decimal to the same nearest `f64` that the TOML parser gives.
fn plain_threats(piece: &str) -> Option<RawScenario> {
    use super::RawThreat;
    let mut threats: Vec<RawThreat> = Vec::with_capacity(piece.len() / 48 + 1);
    for line in piece.split('\n') {
        if line == CUT {
            threats.push(RawThreat::default());
        } else if line.is_empty() {
            continue;
        } else if let Some(v) = line.strip_prefix("position = [") {
            let (x, y) = v.strip_suffix(']')?.split_once(", ")?;
            let t = threats.last_mut()?;
            if t.position.is_some() {
                return None;
            }
            t.position = Some(crate::geom::Vec2::new(plain_number(x)?, plain_number(y)?));
        } else if let Some(v) = line.strip_prefix("strength = ") {
            let t = threats.last_mut()?;
            if t.strength.is_some() {
                return None;
            }
            t.strength = Some(plain_number(v)?);
        } else {
            return None;
        }
    }
    Some(RawScenario { threat: threats, ..RawScenario::default() })
}

/// A TOML integer or float in the plain form of [`plain_threats`], as `f64`.
fn plain_number(v: &str) -> Option<f64> {
    let b = v.as_bytes();
    let mut i = usize::from(b.first() == Some(&b'-'));
    let digits = |i: &mut usize| {
        let from = *i;
        while *i < b.len() && b[*i].is_ascii_digit() {
            *i += 1;
        }
        *i - from
    };
    let int_from = i;
    let int = digits(&mut i);
    if int == 0 || (int > 1 && b[int_from] == b'0') {
        return None;
    }
    let mut float = false;
    if i < b.len() && b[i] == b'.' {
        i += 1;
        if digits(&mut i) == 0 {
            return None;
        }
        float = true;
    }
    if i < b.len() && (b[i] == b'e' || b[i] == b'E') {
        i += 1;
        if i < b.len() && (b[i] == b'+' || b[i] == b'-') {
            i += 1;
        }
        if digits(&mut i) == 0 {
            return None;
        }
        float = true;
    }
    if i != b.len() || (!float && int > 18) {
        return None;
    }
    // An integer is an `i64` in TOML, so `-0` is 0, not -0.0; a float that overflows to an
    // infinity is refused by the TOML parser.
    if float { v.parse::<f64>().ok().filter(|x| x.is_finite()) } else { v.parse::<i64>().ok().map(|n| n as f64) }
}

/// Join `piece` (a piece after the head) into `raw`: arrays of tables appended; any other key
/// given twice, or an array the head already has, is a conflict (`None`).
fn join(raw: &mut RawScenario, head_keys: &[String], piece: RawScenario) -> Option<()> {
    // Destructured so that a new field cannot be forgotten here.
    let RawScenario { name, origin, region, weights, planner, simulation, attrition, uav, target, threat, popup } = piece;
    fn once<T>(into: &mut Option<T>, v: Option<T>) -> Option<()> {
        match (into.is_some(), v) {
            (_, None) => Some(()),
            (false, v) => {
                *into = v;
                Some(())
            }
            (true, Some(_)) => None,
        }
    }
    once(&mut raw.name, name)?;
    once(&mut raw.origin, origin)?;
    once(&mut raw.region, region)?;
    once(&mut raw.weights, weights)?;
    once(&mut raw.planner, planner)?;
    once(&mut raw.simulation, simulation)?;
    once(&mut raw.attrition, attrition)?;
    fn append<T>(into: &mut Vec<T>, v: Vec<T>, key: &str, head_keys: &[String]) -> Option<()> {
        if !v.is_empty() {
            if head_keys.iter().any(|k| k == key) {
                return None;
            }
            into.extend(v);
        }
        Some(())
    }
    append(&mut raw.uav, uav, "uav", head_keys)?;
    append(&mut raw.target, target, "target", head_keys)?;
    append(&mut raw.threat, threat, "threat", head_keys)?;
    append(&mut raw.popup, popup, "popup", head_keys)?;
    Some(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn whole(text: &str) -> Option<RawScenario> {
        toml::from_str(text).ok()
    }

    const HEAD: &str = "name = \"x\"\n[region]\nmin = [0.0, 0.0]\nmax = [10.0, 10.0]\n\n[[uav]]\nid = \"U1\"\nposition = [1.0, 1.0]\n";

    fn threats(n: usize) -> String {
        (0..n).map(|i| format!("[[threat]]\nposition = [{}.5, 2.0]\nstrength = 1.0\n\n", i % 10)).collect()
    }

    #[test]
    fn pieces_join_to_the_whole_files_parse() {
        for pieces in 1..6 {
            let text = format!("{HEAD}{}[[target]]\nid = \"T\"\nposition = [3.0, 3.0]\n{}", threats(7), threats(5));
            let p = parse(&text, pieces).expect("parses in pieces");
            assert_eq!(Some(p), whole(&text), "{pieces} pieces");
            assert_eq!(cuts(&text, pieces)[0], HEAD.len());
        }
    }

    #[test]
    fn a_generated_scenario_parses_in_pieces_as_whole() {
        let g = crate::generate::GenerateParams { threats: 5000, popups: 30, seed: 4, ..Default::default() };
        let text = crate::generate::generate(&g).expect("generates").to_toml_string();
        assert!(text.len() >= MIN_BYTES, "{} bytes", text.len());
        for pieces in [2, 3, 7] {
            assert_eq!(parse(&text, pieces), whole(&text));
            assert!(parse(&text, pieces).is_some());
        }
    }

    #[test]
    fn conflicts_and_broken_pieces_give_up() {
        let t = threats(6);
        let cases = [
            // A table defined twice, once in the head.
            format!("{HEAD}{t}[region]\nmin = [0.0, 0.0]\n"),
            // A static threat array in the head, then [[threat]] tables.
            format!("{HEAD}threat = []\n{t}"),
            // A cut inside a multi-line string and inside a multi-line array.
            format!("{HEAD}name2 = \"\"\"\n{t}\"\"\"\n"),
            format!("[planner]\nx = [\n{t}]\n"),
            // The same table in two pieces after the head.
            format!("{HEAD}{}[weights]\nalpha = 1.0\n{}[weights]\nbeta = 1.0\n", threats(3), threats(3)),
        ];
        for text in &cases {
            // Whatever the whole file's parse says, the pieces never claim another answer.
            for pieces in 1..5 {
                if let Some(p) = parse(text, pieces) {
                    assert_eq!(Some(p), whole(text), "{text}");
                }
            }
        }
        assert!(parse(&cases[0], 2).is_none() && parse(&cases[1], 2).is_none() && parse(&cases[2], 2).is_none());
        assert!(whole(&cases[0]).is_none() && whole(&cases[1]).is_none());
        // No [[threat]] line: nothing to cut.
        assert!(parse(HEAD, 4).is_none());
    }

    #[test]
    fn plain_threat_pieces_read_as_the_toml_parser_reads_them() {
        let plain = [
            "[[threat]]\nposition = [1.5, -2.25]\nstrength = 1.0\n\n[[threat]]\nstrength = 2\nposition = [0, 3e2]\n",
            "[[threat]]\n\n[[threat]]\nposition = [-0.0, 1E-3]\n",
            "[[threat]]\nposition = [123456789012345678, 0.1]\nstrength = 7.25e+1\n",
            "[[threat]]\nposition = [1.7976931348623157e308, 4.9e-324]\n",
            "[[threat]]\nposition = [-0, -0.0]\nstrength = 0e05\n",
            "[[threat]]\nposition = [1e-500, -2.5e-320]\n",
        ];
        for p in plain {
            let fast = plain_threats(p).expect("plain");
            // Debug shows the sign of a zero, which == does not tell.
            assert_eq!(format!("{:?}", Some(fast)), format!("{:?}", whole(p)), "{p}");
        }
        // Valid TOML in another form, or invalid TOML: left to the parser.
        let other = [
            "[[threat]]\nposition = [1_0.0, 2.0]\n",
            "[[threat]]\nposition = [1.0,2.0]\n",
            "[[threat]]\nposition = [1.0, 2.0] # near the road\n",
            "[[threat]]\nstrength = inf\n",
            "[[threat]]\nstrength = +1.0\n",
            "[[threat]]\nstrength = 01.0\n",
            "[[threat]]\nstrength = 1.\n",
            "[[threat]]\nstrength = 1e\n",
            "[[threat]]\nstrength = 1234567890123456789\n",
            "[[threat]]\nstrength = 1e500\n",
            "[[threat]]\nstrength = 1.0\nstrength = 2.0\n",
            "[[threat]]\nposition = [1.0, 2.0, 3.0]\n",
            "[[threat]]\r\nstrength = 1.0\r\n",
            "[[threat]]\nlat_lon = [1.0, 2.0]\n",
            "[[threat]]\nstrength = 1.0\n[[popup]]\ntime = 1.0\n",
            "strength = 1.0\n",
        ];
        for p in other {
            assert_eq!(plain_threats(p), None, "{p}");
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig { cases: 4000, rng_seed: proptest::test_runner::RngSeed::Fixed(12), failure_persistence: None, ..Default::default() })]
        /// Random number-like strings: a plain piece the fast reader accepts always equals the
        /// TOML parser's answer (which then exists).
        #[test]
        fn plain_numbers_are_the_toml_parsers_numbers(
            chars in proptest::collection::vec(proptest::sample::select(vec!['0', '1', '5', '9', '.', 'e', 'E', '-', '+', '_', '3', '0', '0']), 1..24),
        ) {
            let v: String = chars.into_iter().collect();
            let p = format!("[[threat]]\nstrength = {v}\nposition = [{v}, 1.5]\n");
            if let Some(fast) = plain_threats(&p) {
                proptest::prop_assert_eq!(format!("{:?}", Some(fast)), format!("{:?}", whole(&p)), "{}", v);
            }
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig { cases: 2000, rng_seed: proptest::test_runner::RngSeed::Fixed(11), failure_persistence: None, ..Default::default() })]
        /// Random edits of a file with many threat tables: whenever the pieces give an answer,
        /// it is the whole file's (successful) parse.
        #[test]
        fn pieces_never_disagree_with_the_whole_parse(
            edits in proptest::collection::vec((0usize..4000, 0usize..12), 1..5),
            pieces in 1usize..6,
        ) {
            const INSERTS: [&str; 12] = ["[[threat]]\n", "\"\"\"\n", "'''\n", "[\n", "]\n", "[region]\n", "[weights]\nalpha = 1.0\n",
                "threat = []\n", "[[uav]]\nid = \"V\"\n", "x = 1\n", "[threat.a]\n", "{\n"];
            let mut text = format!("{HEAD}{}", threats(40));
            for (at, what) in edits {
                let mut at = at % (text.len() + 1);
                while !text.is_char_boundary(at) { at -= 1; }
                let at = text[..at].rfind('\n').map_or(0, |i| i + 1);
                text.insert_str(at, INSERTS[what]);
            }
            if let Some(p) = parse(&text, pieces) {
                proptest::prop_assert_eq!(Some(p), whole(&text));
            }
        }
    }
}
