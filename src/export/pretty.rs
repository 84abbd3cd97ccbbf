//! The pretty JSON layout of `serde_json::to_vec_pretty` (two-space indent), written with one
//! `write_all` per line break instead of one per indent level: plan.json at 20,000 threats has
//! about two million lines, most of them six levels deep.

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

/// serde_json's `PrettyFormatter` with its default indent, byte for byte (the tests compare).
#[derive(Clone, Debug, Default)]
pub struct Pretty {
    level: usize,
    has_value: bool,
}

impl Pretty {
    /// A line break and the indentation of the current level.
    fn line<W: ?Sized + io::Write>(&self, w: &mut W) -> io::Result<()> {
        let n = self.level.min(MAX_LEVELS);
        w.write_all(&BREAK[..1 + INDENT * n])?;
        for _ in n..self.level {
            w.write_all(&BREAK[1..1 + INDENT])?;
        }
        Ok(())
    }
}

impl Formatter for Pretty {
    fn begin_array<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        self.level += 1;
        self.has_value = false;
        w.write_all(b"[")
    }
    fn end_array<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        self.level -= 1;
        if self.has_value {
            self.line(w)?;
        }
        w.write_all(b"]")
    }
    fn begin_array_value<W: ?Sized + io::Write>(&mut self, w: &mut W, first: bool) -> io::Result<()> {
        if !first {
            w.write_all(b",")?;
        }
        self.line(w)
    }
    fn end_array_value<W: ?Sized + io::Write>(&mut self, _w: &mut W) -> io::Result<()> {
        self.has_value = true;
        Ok(())
    }
    fn begin_object<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        self.level += 1;
        self.has_value = false;
        w.write_all(b"{")
    }
    fn end_object<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        self.level -= 1;
        if self.has_value {
            self.line(w)?;
        }
        w.write_all(b"}")
    }
    fn begin_object_key<W: ?Sized + io::Write>(&mut self, w: &mut W, first: bool) -> io::Result<()> {
        if !first {
            w.write_all(b",")?;
        }
        self.line(w)
    }
    fn begin_object_value<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        w.write_all(b": ")
    }
    fn end_object_value<W: ?Sized + io::Write>(&mut self, _w: &mut W) -> io::Result<()> {
        self.has_value = true;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Serialize;

    fn pretty<T: Serialize>(v: &T) -> Vec<u8> {
        let mut out = Vec::new();
        v.serialize(&mut serde_json::Serializer::with_formatter(&mut out, Pretty::default())).unwrap();
        out
    }

    #[test]
    fn same_bytes_as_serde_json_pretty() {
        // Empty and nested containers, deeper than MAX_LEVELS, numbers, strings, nulls.
        let mut deep = serde_json::json!([1]);
        for i in 0..(MAX_LEVELS + 5) {
            deep = serde_json::json!({ "k": deep, "i": i, "e": [], "o": {} });
        }
        let docs = [
            serde_json::json!([]),
            serde_json::json!({}),
            serde_json::json!({"a": [1.5, -2e-300, null, "x\"y"], "b": {"c": [[], {}], "d": true}}),
            deep,
        ];
        for d in &docs {
            assert_eq!(pretty(d), serde_json::to_vec_pretty(d).unwrap());
        }
    }
}
