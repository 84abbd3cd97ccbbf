//! The JSON layout of every document uavcoop writes: serde_json's pretty layout (two-space
//! indent, one member or element per line), except that an array of scalars stays on one line,
//! `[2214.6, 2182.7]`. Positions, edges, triangles and the graph's edge triples are such arrays:
//! at 20,000 threats this keeps plan.json at 31 MB and 1.0 million lines instead of 45 MB and
//! 2.5 million, which is that much less to format, write and read back.
//!
//! An array is laid out by its first element: if that is an object or an array, every element
//! goes on its own line (serde_json's layout); otherwise the elements follow on the same line,
//! separated by `", "`. Each line break and its indent is one write.

use serde_json::ser::Formatter;
use std::io;

/// A line break followed by indentation for this many levels at most; deeper lines add the
/// rest in further writes.
const MAX_LEVELS: usize = 32;
/// Spaces per indent level (serde_json's default).
const INDENT: usize = 2;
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

/// The formatter: the stack of open containers (its depth is the indent level).
#[derive(Clone, Debug, Default)]
pub struct Pretty {
    open: Vec<Open>,
}

impl Pretty {
    /// The formatter for a value that sits `levels` objects deep in a document (a member's value
    /// formatted on its own): its bytes are those it has in place.
    pub fn nested(levels: usize) -> Pretty {
        Pretty { open: vec![Open::Object { has_value: true }; levels] }
    }

    /// A line break and the indentation of the current level.
    fn line<W: ?Sized + io::Write>(&self, w: &mut W) -> io::Result<()> {
        let level = self.open.len();
        let n = level.min(MAX_LEVELS);
        w.write_all(&BREAK[..1 + INDENT * n])?;
        for _ in n..level {
            w.write_all(&BREAK[1..1 + INDENT])?;
        }
        Ok(())
    }

    /// A container begins: if it is the first element of an array, that array is laid out one
    /// element per line, starting with this one.
    fn container_begins<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        if let Some(top @ Open::Pending) = self.open.last_mut() {
            *top = Open::Lines;
            self.line(w)?;
        }
        Ok(())
    }
}

impl Formatter for Pretty {
    fn begin_array<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        self.container_begins(w)?;
        self.open.push(Open::Empty);
        w.write_all(b"[")
    }
    fn end_array<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        if self.open.pop() == Some(Open::Lines) {
            self.line(w)?;
        }
        w.write_all(b"]")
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
            _ => w.write_all(b", "),
        }
    }
    fn begin_object<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        self.container_begins(w)?;
        self.open.push(Open::Object { has_value: false });
        w.write_all(b"{")
    }
    fn end_object<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        if self.open.pop() == Some(Open::Object { has_value: true }) {
            self.line(w)?;
        }
        w.write_all(b"}")
    }
    fn begin_object_key<W: ?Sized + io::Write>(&mut self, w: &mut W, first: bool) -> io::Result<()> {
        if !first {
            w.write_all(b",")?;
        }
        if let Some(top) = self.open.last_mut() {
            *top = Open::Object { has_value: true };
        }
        self.line(w)
    }
    fn begin_object_value<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        w.write_all(b": ")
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

    /// serde_json's pretty text with every array of scalars joined onto one line: an
    /// independent statement of the layout, by text.
    fn reference(v: &serde_json::Value) -> String {
        use serde_json::Value;
        fn go(v: &Value, level: usize, out: &mut String) {
            let pad = |l: usize| "  ".repeat(l);
            match v {
                Value::Array(a) if a.is_empty() => out.push_str("[]"),
                Value::Array(a) if !matches!(a[0], Value::Array(_) | Value::Object(_)) => {
                    let parts: Vec<String> = a.iter().map(|x| serde_json::to_string_pretty(x).unwrap()).collect();
                    out.push('[');
                    out.push_str(&parts.join(", "));
                    out.push(']');
                }
                Value::Array(a) => {
                    out.push('[');
                    for (i, x) in a.iter().enumerate() {
                        out.push_str(if i == 0 { "\n" } else { ",\n" });
                        out.push_str(&pad(level + 1));
                        go(x, level + 1, out);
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
                        go(x, level + 1, out);
                    }
                    out.push('\n');
                    out.push_str(&pad(level));
                    out.push('}');
                }
                scalar => out.push_str(&serde_json::to_string(scalar).unwrap()),
            }
        }
        let mut out = String::new();
        go(v, 0, &mut out);
        out
    }

    #[test]
    fn arrays_of_scalars_on_one_line_everything_else_as_serde_json_pretty() {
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
            deep,
        ];
        for d in &docs {
            let text = pretty(d);
            assert_eq!(text, reference(d));
            assert_eq!(serde_json::from_str::<serde_json::Value>(&text).unwrap(), *d);
        }
        assert_eq!(pretty(&serde_json::json!({"p": [1.0, 2.0]})), "{\n  \"p\": [1.0, 2.0]\n}");
    }
}
