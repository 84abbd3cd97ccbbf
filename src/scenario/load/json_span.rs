//! Where a field path is written in a JSON document, for the line and column of a validation
//! refusal (serde_json's own errors carry theirs).
//!
//! A small scanner over text that has already parsed as JSON: it walks the document along the
//! path and returns the byte offset of the deepest member key or array element it reaches (the
//! start of the document when not even the first step exists), like [`super::path::offset_of`]
//! does for TOML. It never panics on any input (indices are checked), and it reads each byte at
//! most once, so a refusal costs one pass over the file.

use super::path::{FieldPath, Seg};

struct Scan<'a> {
    b: &'a [u8],
    i: usize,
}

impl Scan<'_> {
    fn peek(&self) -> Option<u8> {
        self.b.get(self.i).copied()
    }

    fn ws(&mut self) {
        while matches!(self.peek(), Some(b' ' | b'\t' | b'\n' | b'\r')) {
            self.i += 1;
        }
    }

    /// Skip a string starting at `"`; returns the range of its raw contents (escapes not decoded).
    fn string(&mut self) -> Option<std::ops::Range<usize>> {
        if self.peek() != Some(b'"') {
            return None;
        }
        self.i += 1;
        let start = self.i;
        loop {
            match self.peek()? {
                b'\\' => self.i += 2,
                b'"' => {
                    let end = self.i;
                    self.i += 1;
                    return Some(start..end);
                }
                _ => self.i += 1,
            }
        }
    }

    /// Skip one value of any kind.
    fn skip_value(&mut self) -> Option<()> {
        self.ws();
        match self.peek()? {
            b'"' => self.string().map(|_| ()),
            open @ (b'{' | b'[') => {
                let close = if open == b'{' { b'}' } else { b']' };
                self.i += 1;
                let mut depth = 1usize;
                while depth > 0 {
                    match self.peek()? {
                        b'"' => {
                            self.string()?;
                        }
                        c if c == open => {
                            depth += 1;
                            self.i += 1;
                        }
                        c if c == close => {
                            depth -= 1;
                            self.i += 1;
                        }
                        b'{' | b'[' | b'}' | b']' => {
                            // Nested brackets of the other kind balance on their own in valid JSON.
                            self.i += 1;
                        }
                        _ => self.i += 1,
                    }
                }
                Some(())
            }
            _ => {
                while !matches!(self.peek(), None | Some(b',' | b'}' | b']' | b' ' | b'\t' | b'\n' | b'\r')) {
                    self.i += 1;
                }
                Some(())
            }
        }
    }

    /// In an object at `{`: move to the value of member `key`; returns the offset of its key.
    fn member(&mut self, key: &str) -> Option<usize> {
        self.ws();
        if self.peek()? != b'{' {
            return None;
        }
        self.i += 1;
        loop {
            self.ws();
            if self.peek()? == b'}' {
                return None;
            }
            let at = self.i;
            let k = self.string()?;
            self.ws();
            if self.peek()? != b':' {
                return None;
            }
            self.i += 1;
            if self.b.get(k) == Some(key.as_bytes()) {
                self.ws();
                return Some(at);
            }
            self.skip_value()?;
            self.ws();
            if self.peek()? == b',' {
                self.i += 1;
            }
        }
    }

    /// In an array at `[`: move to element `n`; returns its offset.
    fn element(&mut self, n: usize) -> Option<usize> {
        self.ws();
        if self.peek()? != b'[' {
            return None;
        }
        self.i += 1;
        for _ in 0..n {
            self.ws();
            if self.peek()? == b']' {
                return None;
            }
            self.skip_value()?;
            self.ws();
            if self.peek()? == b',' {
                self.i += 1;
            }
        }
        self.ws();
        if self.peek()? == b']' {
            return None;
        }
        Some(self.i)
    }
}

/// The byte offset where `path` is written in `text` (a JSON document): the key of the field
/// when it exists, else the deepest existing ancestor; 0 when none.
pub(crate) fn offset_of(text: &str, path: &FieldPath) -> usize {
    let mut s = Scan { b: text.as_bytes(), i: 0 };
    let mut best = 0;
    for seg in &path.0 {
        let found = match seg {
            Seg::Key(k) => s.member(k),
            Seg::Index(n) => s.element(*n),
        };
        match found {
            Some(at) => best = at,
            None => break,
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    const DOC: &str = "{\n  \"name\": \"a \\\" [x\",\n  \"uav\": [\n    {\"id\": \"U1\", \"position\": [1, 2]},\n    {\"id\": \"U2\",\n     \"speed\": -3}\n  ]\n}";

    fn at(path: FieldPath) -> &'static str {
        &DOC[offset_of(DOC, &path)..]
    }

    #[test]
    fn finds_keys_and_elements() {
        assert!(at(FieldPath::key("name")).starts_with("\"name\""));
        assert!(at(FieldPath::item("uav", 1).join("speed")).starts_with("\"speed\": -3"));
        assert!(at(FieldPath::item("uav", 0).join("position")).starts_with("\"position\": [1"));
        assert!(at(FieldPath::item("uav", 1).join("altitude")).starts_with("{\"id\": \"U2\""), "missing: its table");
        assert_eq!(offset_of(DOC, &FieldPath::key("target")), 0);
        assert!(at(FieldPath::item("uav", 9)).starts_with("\"uav\""));
    }

    #[test]
    fn never_panics_on_broken_text() {
        for cut in 0..DOC.len() {
            let _ = offset_of(&DOC[..cut], &FieldPath::item("uav", 1).join("speed"));
        }
        let _ = offset_of("\"\\", &FieldPath::key("a"));
        let _ = offset_of("{\"a\\", &FieldPath::key("a"));
    }
}
