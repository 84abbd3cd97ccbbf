//! Field paths (`uav[2].speed`) and their lines in a TOML document.
//!
//! Validation names the offending field by a [`FieldPath`]. For a TOML file the path is then
//! looked up in the span-preserving parse of the document ([`toml::de::DeTable`]) to find the
//! 1-based line of that field; a field that is missing resolves to the line of the deepest table
//! that exists (its table header, or for the root, line 1). The reverse lookup,
//! [`path_at`], turns the byte offset of a deserialisation error back into a field path.

use std::fmt;
use std::ops::Range;
use toml::Spanned;
use toml::de::{DeTable, DeValue};

/// One step of a [`FieldPath`]: a table key or an array index.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) enum Seg {
    /// A table key.
    Key(String),
    /// A 0-based array index.
    Index(usize),
}

/// The path of a field in the scenario file, e.g. `uav[2].speed`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub(crate) struct FieldPath(pub(crate) Vec<Seg>);

impl FieldPath {
    /// A top-level key.
    pub(crate) fn key(k: &str) -> Self {
        FieldPath(vec![Seg::Key(k.to_owned())])
    }

    /// The element `i` of the array of tables `k` (e.g. `uav[2]`).
    pub(crate) fn item(k: &str, i: usize) -> Self {
        FieldPath(vec![Seg::Key(k.to_owned()), Seg::Index(i)])
    }

    /// This path extended by a key.
    pub(crate) fn join(&self, k: &str) -> Self {
        let mut v = self.0.clone();
        v.push(Seg::Key(k.to_owned()));
        FieldPath(v)
    }
}

impl fmt::Display for FieldPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (n, s) in self.0.iter().enumerate() {
            match s {
                Seg::Key(k) if n == 0 => f.write_str(k)?,
                Seg::Key(k) => write!(f, ".{k}")?,
                Seg::Index(i) => write!(f, "[{i}]")?,
            }
        }
        Ok(())
    }
}

/// The 1-based line of byte `offset` in `text` (offsets past the end count as the last line).
pub(crate) fn line_of_offset(text: &str, offset: usize) -> usize {
    let end = offset.min(text.len());
    1 + text.as_bytes()[..end].iter().filter(|&&b| b == b'\n').count()
}

/// The byte offset where `path` is written in `doc`: the key of the field when it exists, else
/// the deepest existing ancestor (a table of an array of tables: its first key or its span).
pub(crate) fn offset_of(doc: &Spanned<DeTable<'_>>, path: &FieldPath) -> usize {
    let mut table: &DeTable<'_> = doc.get_ref();
    // Start of the deepest node found so far (root: the document start).
    let mut best = 0usize;
    let mut value: Option<&Spanned<DeValue<'_>>> = None;
    for seg in &path.0 {
        match (seg, value) {
            (Seg::Key(k), None) => match table.get_key_value(k.as_str()) {
                Some((key, v)) => {
                    best = key.span().start;
                    value = Some(v);
                }
                None => return best,
            },
            (Seg::Key(k), Some(v)) => match v.get_ref() {
                DeValue::Table(t) => match t.get_key_value(k.as_str()) {
                    Some((key, child)) => {
                        table = t;
                        best = key.span().start;
                        value = Some(child);
                    }
                    None => return best,
                },
                _ => return best,
            },
            (Seg::Index(i), Some(v)) => match v.get_ref() {
                DeValue::Array(a) => match a.get(*i) {
                    Some(el) => {
                        best = table_start(el);
                        value = Some(el);
                    }
                    None => return best,
                },
                _ => return best,
            },
            (Seg::Index(_), None) => return best,
        }
    }
    best
}

/// Where an array element begins. An element of an array of tables (`[[uav]]`) may carry the
/// span of its header or of its body depending on the parser; use the earlier of that span and
/// its first key, so the line is that of the header or of the first field.
fn table_start(el: &Spanned<DeValue<'_>>) -> usize {
    let mut start = el.span().start;
    if let DeValue::Table(t) = el.get_ref() {
        if let Some(first) = t.iter().map(|(k, _)| k.span().start).min() {
            if start == 0 || first < start {
                start = first;
            }
        }
    }
    start
}

/// The deepest field path whose key or value span contains byte `offset` (None: none does).
pub(crate) fn path_at(doc: &Spanned<DeTable<'_>>, offset: usize) -> Option<FieldPath> {
    let mut path = FieldPath::default();
    descend_table(doc.get_ref(), offset, &mut path);
    if path.0.is_empty() { None } else { Some(path) }
}

fn contains(span: Range<usize>, offset: usize) -> bool {
    span.start <= offset && offset < span.end.max(span.start + 1)
}

fn descend_table(t: &DeTable<'_>, offset: usize, path: &mut FieldPath) -> bool {
    for (k, v) in t.iter() {
        path.0.push(Seg::Key(k.get_ref().to_string()));
        if contains(k.span(), offset) || descend_value(v, offset, path) {
            return true;
        }
        path.0.pop();
    }
    false
}

/// Whether `offset` lies in `v` (then `path` is extended to the deepest node containing it).
fn descend_value(v: &Spanned<DeValue<'_>>, offset: usize, path: &mut FieldPath) -> bool {
    match v.get_ref() {
        DeValue::Table(t) => descend_table(t, offset, path) || contains(v.span(), offset),
        DeValue::Array(a) => {
            for (i, el) in a.iter().enumerate() {
                path.0.push(Seg::Index(i));
                if descend_value(el, offset, path) {
                    return true;
                }
                path.0.pop();
            }
            contains(v.span(), offset)
        }
        _ => contains(v.span(), offset),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DOC: &str = "name = \"x\"\n\n[region]\nmin = [0.0, 0.0]\nmax = [1.0,\n  2.0]\n\n[[uav]]\nid = \"a\"\n\n[[uav]]\nid = \"b\"\nspeed = 3.0\n";

    fn doc() -> Spanned<DeTable<'static>> {
        DeTable::parse(DOC).unwrap()
    }

    fn line(path: FieldPath) -> usize {
        line_of_offset(DOC, offset_of(&doc(), &path))
    }

    #[test]
    fn paths_display_like_the_file() {
        assert_eq!(FieldPath::item("uav", 2).join("speed").to_string(), "uav[2].speed");
        assert_eq!(FieldPath::key("region").join("max").to_string(), "region.max");
        assert_eq!(FieldPath::key("name").to_string(), "name");
    }

    #[test]
    fn lines_of_offsets() {
        assert_eq!(line_of_offset("a\nb\nc", 0), 1);
        assert_eq!(line_of_offset("a\nb\nc", 2), 2);
        assert_eq!(line_of_offset("a\nb\nc", 999), 3);
        assert_eq!(line_of_offset("", 0), 1);
    }

    #[test]
    fn present_fields_resolve_to_their_key() {
        assert_eq!(line(FieldPath::key("name")), 1);
        assert_eq!(line(FieldPath::key("region").join("max")), 5);
        assert_eq!(line(FieldPath::item("uav", 1).join("speed")), 13);
        assert_eq!(line(FieldPath::item("uav", 0).join("id")), 9);
    }

    #[test]
    fn missing_fields_resolve_to_their_table() {
        let l = line(FieldPath::item("uav", 0).join("speed"));
        assert!(l == 8 || l == 9, "header or first key of uav[0]: {l}");
        assert_eq!(line(FieldPath::key("region").join("nothing")), 3);
        assert_eq!(line(FieldPath::key("target")), 1);
        assert_eq!(line(FieldPath::item("uav", 7).join("id")), 8, "the array's key");
    }

    #[test]
    fn offsets_resolve_to_paths() {
        let d = doc();
        let at = |needle: &str| path_at(&d, DOC.find(needle).unwrap()).map(|p| p.to_string());
        assert_eq!(at("speed").as_deref(), Some("uav[1].speed"));
        assert_eq!(at("3.0").as_deref(), Some("uav[1].speed"));
        assert_eq!(at("2.0").as_deref(), Some("region.max[1]"));
        assert_eq!(at("\"a\"").as_deref(), Some("uav[0].id"));
    }
}
