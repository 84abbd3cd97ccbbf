//! The JSON layout of every document uavcoop writes: serde_json's pretty layout (two-space
//! indent, one member or element per line), except for two kinds of value kept on one line:
//!
//! - an array of scalars, `[2214.6, 2182.7]`;
//! - an object that is an element of an array and holds no object (its members are scalars and
//!   arrays of any depth of scalars): `{"kind": "midpoint", "position": [3288.3, 124.7]}`, and
//!   a waypoint with `"edge": [[15445.9, 11799.0], [15818.2, 11422.0]]` on its line.
//!
//! Positions, edges, triangles, the graph's nodes and edge triples, waypoints, trajectory pieces
//! and the pattern table's rows are such values: at 20,000 threats plan.json is 24 MB in
//! 0.27 million lines instead of 45 MB in 2.5 million with serde_json's layout, which is that
//! much less to format, write and read back, and a graph node or a waypoint is one line to grep.
//!
//! Outside such objects an array is laid out by its first element: if that is an object or an
//! array, every element goes on its own line (serde_json's layout); otherwise the elements follow
//! on the same line, separated by `", "`.
//!
//! *How, streaming.* An object that begins as an element of an array is *held*: its text goes to
//! a buffer, in the one-line form, until it ends (the buffer is then written as its line) or an
//! object begins inside it. Then the held text is *replayed*: read back token by token through
//! the pretty layout, which writes it out and rebuilds the stack of open containers exactly as
//! if it had never been held, and the document goes on from there. Only the objects that do not
//! fit on a line (a route, whose waypoints are objects) are replayed, and only up to their first
//! nested object. Each line break and its indent is one write.

use serde_json::ser::{CharEscape, CompactFormatter, Formatter};
use std::io::{self, Write};

/// A line break followed by indentation for this many levels at most; deeper lines add the
/// rest in further writes.
const MAX_LEVELS: usize = 32;
/// Spaces per indent level (serde_json's default).
pub(super) const INDENT: usize = 2;
/// `\n` followed by `MAX_LEVELS` indents.
const BREAK: [u8; 1 + INDENT * MAX_LEVELS] = {
    let mut b = [b' '; 1 + INDENT * MAX_LEVELS];
    b[0] = b'\n';
    b
};

/// The state of an open container.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Open {
    /// An object, and whether it has a member yet.
    Object { has_value: bool },
    /// An array with no element yet.
    Empty,
    /// An array whose first element has begun and is not yet known to be a container.
    Pending,
    /// An array of scalars, on one line.
    Inline,
    /// An array of containers, one per line.
    Lines,
}

/// The formatter: the stack of open containers (its depth is the indent level), and the object
/// held for one line, if any.
#[derive(Clone, Debug, Default)]
pub struct Pretty {
    open: Vec<Open>,
    /// Stack depth of the held object (its own entry included); 0 when none is held.
    held_at: usize,
    /// The held object's text so far in the one-line form, from its `{`.
    held: Vec<u8>,
    /// While replaying held text: no object is held.
    replaying: bool,
}

/// `$body` with `$o` the output: the held object's buffer while one is held, else the writer.
macro_rules! out {
    ($self:ident, $w:ident, |$o:ident| $body:expr) => {
        if $self.held_at != 0 {
            let $o = &mut $self.held;
            $body
        } else {
            let $o = $w;
            $body
        }
    };
}

impl Pretty {
    /// The formatter for a value that sits `levels` objects deep in a document (a member's value
    /// formatted on its own): its bytes are those it has in place.
    pub fn nested(levels: usize) -> Pretty {
        Pretty { open: vec![Open::Object { has_value: true }; levels], ..Pretty::default() }
    }

    /// A line break and the indentation of `level`.
    fn line_at<W: ?Sized + io::Write>(level: usize, w: &mut W) -> io::Result<()> {
        let n = level.min(MAX_LEVELS);
        w.write_all(&BREAK[..1 + INDENT * n])?;
        for _ in n..level {
            w.write_all(&BREAK[1..1 + INDENT])?;
        }
        Ok(())
    }

    /// A line break and the indentation of the current level.
    fn line<W: ?Sized + io::Write>(&self, w: &mut W) -> io::Result<()> {
        Self::line_at(self.open.len(), w)
    }

    /// The held object needs lines after all: replay its text so far through the pretty layout
    /// (which writes it and rebuilds the open containers inside it) and stop holding.
    fn release<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        if self.held_at == 0 {
            return Ok(());
        }
        self.open.truncate(self.held_at - 1);
        self.held_at = 0;
        let text = std::mem::take(&mut self.held);
        self.replaying = true;
        let replayed = self.replay(w, &text);
        self.replaying = false;
        self.held = text;
        self.held.clear();
        replayed
    }

    /// Feed `text` (a prefix of one value in the one-line form this formatter holds: no
    /// whitespace but the `", "` and `": "` separators, no object but the first `{`) through the
    /// formatter to `w`.
    fn replay<W: ?Sized + io::Write>(&mut self, w: &mut W, text: &[u8]) -> io::Result<()> {
        // `first`: an array has just begun, so the next value is its first element. `key`: an
        // object has just begun or a separator passed inside one, so the next string is a key.
        let (mut first, mut key) = (false, false);
        let mut i = 0;
        while i < text.len() {
            let c = text[i];
            let token = match c {
                b'"' => {
                    let mut j = i + 1;
                    while text[j] != b'"' {
                        j += if text[j] == b'\\' { 2 } else { 1 };
                    }
                    &text[i..=j]
                }
                b'{' | b'[' | b']' => &text[i..=i],
                b',' | b':' => &text[i..i + 2],
                _ => {
                    let end = text[i..].iter().position(|b| matches!(b, b',' | b']')).map_or(text.len(), |k| i + k);
                    &text[i..end]
                }
            };
            i += token.len();
            let in_object = matches!(self.open.last(), Some(Open::Object { .. }));
            match c {
                b'{' => {
                    self.begin_object(w)?;
                    key = true;
                }
                b'[' => {
                    if std::mem::take(&mut first) {
                        self.begin_array_value(w, true)?;
                    }
                    self.begin_array(w)?;
                    first = true;
                }
                b']' => {
                    first = false;
                    self.end_array(w)?;
                }
                b',' if in_object => key = true,
                b',' => self.begin_array_value(w, false)?,
                b':' => self.begin_object_value(w)?,
                _ if key => {
                    key = false;
                    let has_value = matches!(self.open.last(), Some(Open::Object { has_value: true }));
                    self.begin_object_key(w, !has_value)?;
                    w.write_all(token)?;
                }
                _ => {
                    if std::mem::take(&mut first) {
                        self.begin_array_value(w, true)?;
                    }
                    w.write_all(token)?;
                }
            }
        }
        if first {
            // The text ends with an array's `[` and the object that releases it is that array's
            // first element, announced while held.
            self.begin_array_value(w, true)?;
        }
        Ok(())
    }

    /// A container begins: if it is the first element of an array, that array is laid out one
    /// element per line, starting with this one; inside a held object, on the same line.
    fn container_begins<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        if let Some(top @ Open::Pending) = self.open.last_mut() {
            if self.held_at != 0 {
                *top = Open::Inline;
            } else {
                *top = Open::Lines;
                self.line(w)?;
            }
        }
        Ok(())
    }
}

impl Formatter for Pretty {
    fn write_null<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        out!(self, w, |o| CompactFormatter.write_null(o))
    }
    fn write_bool<W: ?Sized + io::Write>(&mut self, w: &mut W, v: bool) -> io::Result<()> {
        out!(self, w, |o| CompactFormatter.write_bool(o, v))
    }
    fn write_i8<W: ?Sized + io::Write>(&mut self, w: &mut W, v: i8) -> io::Result<()> {
        out!(self, w, |o| CompactFormatter.write_i8(o, v))
    }
    fn write_i16<W: ?Sized + io::Write>(&mut self, w: &mut W, v: i16) -> io::Result<()> {
        out!(self, w, |o| CompactFormatter.write_i16(o, v))
    }
    fn write_i32<W: ?Sized + io::Write>(&mut self, w: &mut W, v: i32) -> io::Result<()> {
        out!(self, w, |o| CompactFormatter.write_i32(o, v))
    }
    fn write_i64<W: ?Sized + io::Write>(&mut self, w: &mut W, v: i64) -> io::Result<()> {
        out!(self, w, |o| CompactFormatter.write_i64(o, v))
    }
    fn write_i128<W: ?Sized + io::Write>(&mut self, w: &mut W, v: i128) -> io::Result<()> {
        out!(self, w, |o| CompactFormatter.write_i128(o, v))
    }
    fn write_u8<W: ?Sized + io::Write>(&mut self, w: &mut W, v: u8) -> io::Result<()> {
        out!(self, w, |o| CompactFormatter.write_u8(o, v))
    }
    fn write_u16<W: ?Sized + io::Write>(&mut self, w: &mut W, v: u16) -> io::Result<()> {
        out!(self, w, |o| CompactFormatter.write_u16(o, v))
    }
    fn write_u32<W: ?Sized + io::Write>(&mut self, w: &mut W, v: u32) -> io::Result<()> {
        out!(self, w, |o| CompactFormatter.write_u32(o, v))
    }
    fn write_u64<W: ?Sized + io::Write>(&mut self, w: &mut W, v: u64) -> io::Result<()> {
        out!(self, w, |o| CompactFormatter.write_u64(o, v))
    }
    fn write_u128<W: ?Sized + io::Write>(&mut self, w: &mut W, v: u128) -> io::Result<()> {
        out!(self, w, |o| CompactFormatter.write_u128(o, v))
    }
    fn write_f32<W: ?Sized + io::Write>(&mut self, w: &mut W, v: f32) -> io::Result<()> {
        out!(self, w, |o| CompactFormatter.write_f32(o, v))
    }
    fn write_f64<W: ?Sized + io::Write>(&mut self, w: &mut W, v: f64) -> io::Result<()> {
        out!(self, w, |o| CompactFormatter.write_f64(o, v))
    }
    fn write_number_str<W: ?Sized + io::Write>(&mut self, w: &mut W, v: &str) -> io::Result<()> {
        out!(self, w, |o| CompactFormatter.write_number_str(o, v))
    }
    fn begin_string<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        out!(self, w, |o| CompactFormatter.begin_string(o))
    }
    fn end_string<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        out!(self, w, |o| CompactFormatter.end_string(o))
    }
    fn write_string_fragment<W: ?Sized + io::Write>(&mut self, w: &mut W, v: &str) -> io::Result<()> {
        out!(self, w, |o| CompactFormatter.write_string_fragment(o, v))
    }
    fn write_char_escape<W: ?Sized + io::Write>(&mut self, w: &mut W, v: CharEscape) -> io::Result<()> {
        out!(self, w, |o| CompactFormatter.write_char_escape(o, v))
    }
    fn write_raw_fragment<W: ?Sized + io::Write>(&mut self, w: &mut W, v: &str) -> io::Result<()> {
        out!(self, w, |o| CompactFormatter.write_raw_fragment(o, v))
    }

    fn begin_array<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        self.container_begins(w)?;
        self.open.push(Open::Empty);
        out!(self, w, |o| o.write_all(b"["))
    }
    fn end_array<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        if self.open.pop() == Some(Open::Lines) {
            self.line(w)?;
        }
        out!(self, w, |o| o.write_all(b"]"))
    }
    fn begin_array_value<W: ?Sized + io::Write>(&mut self, w: &mut W, first: bool) -> io::Result<()> {
        let Some(top) = self.open.last_mut() else { return Ok(()) };
        if first {
            *top = Open::Pending;
            return Ok(());
        }
        if *top == Open::Pending {
            // The first element was a scalar: the whole array is.
            *top = Open::Inline;
        }
        match *top {
            Open::Lines => {
                w.write_all(b",")?;
                self.line(w)
            }
            _ => out!(self, w, |o| o.write_all(b", ")),
        }
    }
    fn begin_object<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        // An object inside the held one: that one needs lines.
        self.release(w)?;
        self.container_begins(w)?;
        let element = self.open.last() == Some(&Open::Lines) && !self.replaying;
        self.open.push(Open::Object { has_value: false });
        if element {
            self.held_at = self.open.len();
            self.held.push(b'{');
            Ok(())
        } else {
            w.write_all(b"{")
        }
    }
    fn end_object<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        if self.held_at == self.open.len() {
            // The held object ends on its line.
            self.open.pop();
            self.held.push(b'}');
            w.write_all(&self.held)?;
            self.held.clear();
            self.held_at = 0;
            return Ok(());
        }
        if self.open.pop() == Some(Open::Object { has_value: true }) {
            self.line(w)?;
        }
        w.write_all(b"}")
    }
    fn begin_object_key<W: ?Sized + io::Write>(&mut self, w: &mut W, first: bool) -> io::Result<()> {
        if let Some(top) = self.open.last_mut() {
            *top = Open::Object { has_value: true };
        }
        if self.held_at != 0 {
            // Keys inside the held object are its own (a nested object releases it).
            if !first {
                self.held.extend_from_slice(b", ");
            }
            return Ok(());
        }
        if !first {
            w.write_all(b",")?;
        }
        self.line(w)
    }
    fn begin_object_value<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        out!(self, w, |o| o.write_all(b": "))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Serialize;

    fn pretty<T: Serialize>(v: &T) -> String {
        let mut out = Vec::new();
        v.serialize(&mut serde_json::Serializer::with_formatter(&mut out, Pretty::default())).unwrap();
        String::from_utf8(out).unwrap()
    }

    /// serde_json's pretty text with every array of scalars joined onto one line, and every
    /// object that is an array element and holds no object: an independent statement of the
    /// layout, by text.
    fn reference(v: &serde_json::Value) -> String {
        use serde_json::Value;
        fn has_object(v: &Value) -> bool {
            match v {
                Value::Object(_) => true,
                Value::Array(a) => a.iter().any(has_object),
                _ => false,
            }
        }
        /// The one-line form.
        fn line(v: &Value) -> String {
            match v {
                Value::Array(a) => format!("[{}]", a.iter().map(line).collect::<Vec<_>>().join(", ")),
                Value::Object(o) => format!(
                    "{{{}}}",
                    o.iter().map(|(k, x)| format!("{}: {}", serde_json::to_string(k).unwrap(), line(x))).collect::<Vec<_>>().join(", ")
                ),
                scalar => serde_json::to_string(scalar).unwrap(),
            }
        }
        fn go(v: &Value, level: usize, element: bool, out: &mut String) {
            let pad = |l: usize| "  ".repeat(l);
            match v {
                Value::Object(o) if element && !o.values().any(has_object) => out.push_str(&line(v)),
                Value::Array(a) if a.is_empty() => out.push_str("[]"),
                Value::Array(a) if !matches!(a[0], Value::Array(_) | Value::Object(_)) => {
                    let parts: Vec<String> = a.iter().map(|x| { let mut s = String::new(); go(x, level + 1, false, &mut s); s }).collect();
                    out.push('[');
                    out.push_str(&parts.join(", "));
                    out.push(']');
                }
                Value::Array(a) => {
                    out.push('[');
                    for (i, x) in a.iter().enumerate() {
                        out.push_str(if i == 0 { "\n" } else { ",\n" });
                        out.push_str(&pad(level + 1));
                        go(x, level + 1, true, out);
                    }
                    out.push('\n');
                    out.push_str(&pad(level));
                    out.push(']');
                }
                Value::Object(o) if o.is_empty() => out.push_str("{}"),
                Value::Object(o) => {
                    out.push('{');
                    for (i, (k, x)) in o.iter().enumerate() {
                        out.push_str(if i == 0 { "\n" } else { ",\n" });
                        out.push_str(&pad(level + 1));
                        out.push_str(&serde_json::to_string(k).unwrap());
                        out.push_str(": ");
                        go(x, level + 1, false, out);
                    }
                    out.push('\n');
                    out.push_str(&pad(level));
                    out.push('}');
                }
                scalar => out.push_str(&serde_json::to_string(scalar).unwrap()),
            }
        }
        let mut out = String::new();
        go(v, 0, false, &mut out);
        out
    }

    #[test]
    fn flat_arrays_and_array_elements_without_objects_on_one_line_everything_else_as_serde_json_pretty() {
        // Empty and nested containers, deeper than MAX_LEVELS, numbers, strings, nulls.
        let mut deep = serde_json::json!([1]);
        for i in 0..(MAX_LEVELS + 5) {
            deep = serde_json::json!({ "k": deep, "i": i, "e": [], "o": {}, "p": [[1.5, 2.0], [3.0, -4.5]] });
        }
        let docs = [
            serde_json::json!([]),
            serde_json::json!({}),
            serde_json::json!(7),
            serde_json::json!([1, 2, 3]),
            serde_json::json!({"a": [1.5, -2e-300, null, "x\"y"], "b": {"c": [[], {}], "d": true}}),
            serde_json::json!([{"a": [0.0, 1.0]}, {"b": [[0, 1], [2, 3]]}, [], [{}]]),
            // Held objects: kept, released by a nested object or an array of containers (first
            // or later member), mixed arrays, objects in arrays in held objects.
            serde_json::json!([{"k": "m", "p": [1.5, 2.0], "e": [], "n": null}, {}, {"a": 1, "o": {}}, {"a": 1, "w": [[1, 2], [3]]}]),
            serde_json::json!({"r": [{"a": [1, [2, 3]], "b": [1, {"c": 2}], "d": 4}, {"x": [{"y": [{"z": 1}]}], "t": true}]}),
            serde_json::json!([[{"a": 1}, {"b": [2]}], [{"c": {"d": [{"e": 5}]}}]]),
            deep,
        ];
        for d in &docs {
            let text = pretty(d);
            assert_eq!(text, reference(d));
            assert_eq!(serde_json::from_str::<serde_json::Value>(&text).unwrap(), *d);
        }
        assert_eq!(pretty(&serde_json::json!({"p": [1.0, 2.0]})), "{\n  \"p\": [1.0, 2.0]\n}");
        assert_eq!(
            pretty(&serde_json::json!({"n": [{"k": "m", "w": [[1.0, 2.0], []]}, {"k": "t", "w": [[0], {"z": 1}]}]})),
            "{\n  \"n\": [\n    {\"k\": \"m\", \"w\": [[1.0, 2.0], []]},\n    {\n      \"k\": \"t\",\n      \"w\": [\n        [0],\n        {\"z\": 1}\n      ]\n    }\n  ]\n}"
        );
    }

    /// A random document: nested objects and arrays (of mixed kinds, often empty) of scalars.
    fn random_value(rng: &mut impl rand::Rng, depth: usize) -> serde_json::Value {
        use serde_json::Value;
        let scalar = |rng: &mut dyn rand::RngCore| -> Value {
            match rand::Rng::random_range(rng, 0..5) {
                0 => Value::Null,
                1 => Value::Bool(rand::Rng::random(rng)),
                2 => serde_json::json!(rand::Rng::random_range(rng, -1000i64..1000)),
                3 => serde_json::json!(rand::Rng::random_range(rng, -1e6..1e6)),
                _ => Value::String(["", "a", "x\"y", "é\n"][rand::Rng::random_range(rng, 0..4)].into()),
            }
        };
        let kind = if depth == 0 { 0 } else { rng.random_range(0..3) };
        let len = rng.random_range(0..4);
        match kind {
            0 => scalar(rng),
            1 => Value::Array((0..len).map(|_| random_value(rng, depth - 1)).collect()),
            _ => Value::Object((0..len).map(|i| (format!("{}{i}", ["k", "a\"b", "\\", ", "][i % 4]), random_value(rng, depth - 1))).collect()),
        }
    }

    #[test]
    fn random_documents_take_the_reference_layout() {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for _ in 0..5000 {
            let d = random_value(&mut rng, 5);
            let text = pretty(&d);
            assert_eq!(text, reference(&d), "{d}");
            assert_eq!(serde_json::from_str::<serde_json::Value>(&text).unwrap(), d);
        }
    }
}
