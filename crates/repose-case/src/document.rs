//! The parsed TOML document with its spans: turns byte spans into key paths and lines, and
//! deserializes the schema item by item so that one bad item does not hide the problems of the
//! others.
//!
//! Within one item (a material, a wall, `[simulation]`), serde stops at the first error. To report
//! every problem of the item too, the offending key is taken out of a copy of the item and the
//! item is read again, until it reads or nothing more can be taken out.

use std::collections::{BTreeSet, HashMap};
use std::ops::Range;

use serde::de::{DeserializeOwned, IntoDeserializer};
use toml::Spanned;
use toml::de::{DeTable, DeValue};

use crate::errors::{CaseError, CaseErrors, ErrorKind, Location, nearest};

/// The document: its text, its tree and the span of every key path.
pub(crate) struct Document<'a> {
    text: &'a str,
    file: String,
    root: Spanned<DeValue<'a>>,
    keys: HashMap<String, Range<usize>>,
}

/// Appends a key to a path, quoting it where it is not a bare TOML key.
pub(crate) fn join(path: &str, key: &str) -> String {
    let bare = !key.is_empty()
        && key
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    let key = if bare {
        key.to_string()
    } else {
        format!("{key:?}")
    };
    if path.is_empty() {
        key
    } else {
        format!("{path}.{key}")
    }
}

/// Appends an array index to a path.
pub(crate) fn index(path: &str, i: usize) -> String {
    format!("{path}[{i}]")
}

/// How a key path reads in a message: `[materials.pellet]`, `particles[2]`, or "the top level".
pub(crate) fn table_name(path: &str) -> String {
    if path.is_empty() {
        "the top level of the file".to_string()
    } else if path.ends_with(']') {
        path.to_string()
    } else {
        format!("[{path}]")
    }
}

#[derive(Clone, Debug)]
enum Segment {
    Key(String),
    Index(usize),
}

fn contains(outer: &Range<usize>, inner: &Range<usize>) -> bool {
    outer.start <= inner.start && inner.end <= outer.end && outer.start < outer.end
}

/// The deepest node whose key or value span contains `span`: its path from `value`, and whether
/// the span is that of the key itself.
fn locate(value: &Spanned<DeValue<'_>>, span: &Range<usize>) -> (Vec<Segment>, bool) {
    fn walk(
        value: &Spanned<DeValue<'_>>,
        span: &Range<usize>,
        path: &mut Vec<Segment>,
        best: &mut Option<(Vec<Segment>, bool, usize)>,
    ) {
        match value.get_ref() {
            DeValue::Table(t) => {
                for (k, v) in t.iter() {
                    path.push(Segment::Key(k.get_ref().to_string()));
                    let depth = path.len();
                    if contains(&k.span(), span) && best.as_ref().is_none_or(|b| b.2 <= depth) {
                        *best = Some((path.clone(), true, depth));
                    }
                    if contains(&v.span(), span) && best.as_ref().is_none_or(|b| b.2 < depth) {
                        *best = Some((path.clone(), false, depth));
                    }
                    walk(v, span, path, best);
                    path.pop();
                }
            }
            DeValue::Array(a) => {
                for (i, v) in a.iter().enumerate() {
                    path.push(Segment::Index(i));
                    let depth = path.len();
                    if contains(&v.span(), span) && best.as_ref().is_none_or(|b| b.2 < depth) {
                        *best = Some((path.clone(), false, depth));
                    }
                    walk(v, span, path, best);
                    path.pop();
                }
            }
            _ => {}
        }
    }
    let mut best = None;
    walk(value, span, &mut Vec::new(), &mut best);
    best.map(|(p, k, _)| (p, k)).unwrap_or_default()
}

fn render(base: &str, segments: &[Segment]) -> String {
    let mut p = base.to_string();
    for s in segments {
        p = match s {
            Segment::Key(k) => join(&p, k),
            Segment::Index(i) => index(&p, *i),
        };
    }
    p
}

/// Removes the innermost key of `segments` from `value`; returns whether a key was removed.
fn remove(value: &mut Spanned<DeValue<'_>>, segments: &[Segment]) -> bool {
    let Some(last_key) = segments.iter().rposition(|s| matches!(s, Segment::Key(_))) else {
        return false;
    };
    let mut node = value;
    for s in &segments[..last_key] {
        let next = match (node.get_mut(), s) {
            (DeValue::Table(t), Segment::Key(k)) => t.get_mut(k.as_str()),
            (DeValue::Array(a), Segment::Index(i)) => a.get_mut(*i),
            _ => None,
        };
        match next {
            Some(n) => node = n,
            None => return false,
        }
    }
    match (node.get_mut(), &segments[last_key]) {
        (DeValue::Table(t), Segment::Key(k)) => t.remove(k.as_str()).is_some(),
        _ => false,
    }
}

/// The backquoted names of a serde message such as "expected one of `a`, `b`".
fn quoted_names(text: &str) -> Vec<String> {
    text.split('`')
        .enumerate()
        .filter(|(i, _)| i % 2 == 1)
        .map(|(_, s)| s.to_string())
        .collect()
}

/// The first backquoted name of a message, and the names quoted after "expected".
fn name_and_expected(message: &str) -> (String, Vec<String>) {
    let name = quoted_names(message).into_iter().next().unwrap_or_default();
    let expected = message
        .split_once("expected")
        .map(|(_, rest)| quoted_names(rest))
        .unwrap_or_default();
    (name, expected)
}

fn did_you_mean(word: &str, known: &[String]) -> String {
    match nearest(word, known.iter().map(String::as_str)) {
        Some(k) => format!("; did you mean `{k}`?"),
        None => String::new(),
    }
}

fn list(names: &[String]) -> String {
    names.join(", ")
}

impl<'a> Document<'a> {
    /// Parses `text`; every syntax error becomes a [`CaseError`] with its line.
    pub(crate) fn parse(text: &'a str, file: &str) -> Result<Self, CaseErrors> {
        let (table, errors) = DeTable::parse_recoverable(text);
        if !errors.is_empty() {
            let mut out = CaseErrors::default();
            for e in errors {
                let location = e.span().map(|s| Location::of_offset(text, s.start));
                let mut message = e.message().trim().to_string();
                if message.is_empty() {
                    message = "malformed TOML".into();
                }
                out.errors.push(CaseError {
                    kind: ErrorKind::Syntax,
                    file: file.to_string(),
                    location,
                    key: String::new(),
                    message: format!("malformed TOML: {message}"),
                    hint: Some(
                        "check the quotes, brackets and `=` on this line (strings need quotes, \
                         arrays [ ], inline tables { })"
                            .into(),
                    ),
                });
            }
            return Err(out);
        }
        let span = table.span();
        let root = Spanned::new(span, DeValue::Table(table.into_inner()));
        let mut keys = HashMap::new();
        index_keys(&root, "", &mut keys);
        Ok(Self {
            text,
            file: file.to_string(),
            root,
            keys,
        })
    }

    /// The root table.
    pub(crate) fn root(&self) -> &DeTable<'a> {
        match self.root.get_ref() {
            DeValue::Table(t) => t,
            _ => unreachable!("the root of a document is a table"),
        }
    }

    /// The file label used in messages.
    pub(crate) fn file(&self) -> &str {
        &self.file
    }

    /// The line of `key`, or of the nearest enclosing key that has one.
    pub(crate) fn location(&self, key: &str) -> Option<Location> {
        let mut k = key;
        loop {
            if let Some(span) = self.keys.get(k) {
                return Some(Location::of_offset(self.text, span.start));
            }
            // Strip the last `.segment` or `[index]`.
            let cut = k.rfind(['.', '['])?;
            k = &k[..cut];
        }
    }

    /// A problem at `key`, located in this document.
    pub(crate) fn error(
        &self,
        kind: ErrorKind,
        key: impl Into<String>,
        message: impl Into<String>,
    ) -> CaseError {
        let key = key.into();
        CaseError {
            kind,
            file: self.file.clone(),
            location: self.location(&key),
            key,
            message: message.into(),
            hint: None,
        }
    }

    /// Reads `value` (found at `path`) as a `T`, collecting every problem into `errors`.
    /// Returns `None` when there was any problem.
    pub(crate) fn item<T: DeserializeOwned>(
        &self,
        value: &Spanned<DeValue<'a>>,
        path: &str,
        errors: &mut Vec<CaseError>,
    ) -> Option<T> {
        let mut work = value.clone();
        let mut removed: BTreeSet<String> = BTreeSet::new();
        let mut failed = false;
        for _ in 0..200 {
            let e = match T::deserialize(work.clone().into_deserializer()) {
                Ok(t) => return (!failed).then_some(t),
                Err(e) => e,
            };
            failed = true;
            let span = e.span().unwrap_or(value.span());
            let (segments, on_key) = locate(&work, &span);
            let full = render(path, &segments);
            let message = e.message().trim().to_string();
            let location = Some(Location::of_offset(self.text, span.start));
            let mut push = |kind, key: String, message: String, hint: Option<String>| {
                errors.push(CaseError {
                    kind,
                    file: self.file.clone(),
                    location,
                    key,
                    message,
                    hint,
                })
            };
            // The table the problem is in, for messages.
            let table_of = |segments: &[Segment]| {
                let n = segments.len().saturating_sub(1);
                render(path, &segments[..n])
            };
            if message.starts_with("unknown field `") {
                let (name, expected) = name_and_expected(&message);
                let table = table_of(&segments);
                push(
                    ErrorKind::UnknownKey,
                    full.clone(),
                    format!(
                        "unknown key `{name}` in {}{}",
                        table_name(&table),
                        did_you_mean(&name, &expected)
                    ),
                    Some(if expected.is_empty() {
                        "this table takes no keys".into()
                    } else {
                        format!("the keys of {} are: {}", table_name(&table), list(&expected))
                    }),
                );
            } else if message.starts_with("missing field `") {
                let (name, _) = name_and_expected(&message);
                if removed.contains(&join(&full, &name)) {
                    // Already reported as a bad value.
                    break;
                }
                push(
                    ErrorKind::MissingKey,
                    join(&full, &name),
                    format!("missing key `{name}` in {}", table_name(&full)),
                    Some(format!("add `{name} = ...` to {}", table_name(&full))),
                );
                break;
            } else if message.starts_with("unknown variant `") {
                let (name, expected) = name_and_expected(&message);
                if on_key {
                    let table = table_of(&segments);
                    push(
                        ErrorKind::UnknownKey,
                        full.clone(),
                        format!(
                            "unknown key `{name}` in {}{}",
                            table_name(&table),
                            did_you_mean(&name, &expected)
                        ),
                        Some(format!(
                            "{} is defined by one of: {}",
                            table_name(&table),
                            list(&expected)
                        )),
                    );
                } else {
                    push(
                        ErrorKind::InvalidValue,
                        full.clone(),
                        format!("`{name}` is not a choice here{}", did_you_mean(&name, &expected)),
                        Some(format!("the choices are: {}", list(&expected))),
                    );
                }
            } else if message.starts_with("wanted exactly 1 element") {
                if !removed.is_empty() {
                    break;
                }
                let none = message.contains("found 0");
                push(
                    ErrorKind::InvalidValue,
                    full.clone(),
                    format!(
                        "{} must have exactly one key that defines it; it has {}",
                        table_name(&full),
                        if none { "none" } else { "more than one" }
                    ),
                    full.starts_with("shapes.")
                        .then(|| "a shape is defined by `spheres = [[x, y, z, radius], ...]`".into()),
                );
                break;
            } else {
                let (kind, text) = if let Some(rest) = message.strip_prefix("invalid type: ") {
                    (ErrorKind::InvalidValue, format!("wrong type: {rest}"))
                } else if let Some(rest) = message.strip_prefix("invalid length ") {
                    (ErrorKind::InvalidValue, format!("wrong number of elements: {rest}"))
                } else {
                    (ErrorKind::InvalidValue, message.clone())
                };
                push(kind, full.clone(), text, None);
            }
            // Take the offending key out and read the item again.
            let innermost = segments
                .iter()
                .rposition(|s| matches!(s, Segment::Key(_)))
                .map(|i| render(path, &segments[..=i]));
            if !remove(&mut work, &segments) {
                break;
            }
            if let Some(k) = innermost {
                removed.insert(k);
            }
        }
        None
    }
}

fn index_keys(value: &Spanned<DeValue<'_>>, path: &str, keys: &mut HashMap<String, Range<usize>>) {
    match value.get_ref() {
        DeValue::Table(t) => {
            for (k, v) in t.iter() {
                let p = join(path, k.get_ref());
                keys.insert(p.clone(), k.span());
                index_keys(v, &p, keys);
            }
        }
        DeValue::Array(a) => {
            for (i, v) in a.iter().enumerate() {
                if matches!(v.get_ref(), DeValue::Table(_) | DeValue::Array(_)) {
                    let p = index(path, i);
                    keys.insert(p.clone(), v.span());
                    index_keys(v, &p, keys);
                }
            }
        }
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::schema::MaterialSpec;

    fn read<T: DeserializeOwned>(text: &str, key: &str) -> (Option<T>, Vec<CaseError>) {
        let doc = Document::parse(text, "t.toml").unwrap();
        let mut errors = Vec::new();
        let v = doc.root().get(key).unwrap().clone();
        let t = doc.item::<T>(&v, key, &mut errors);
        (t, errors)
    }

    #[test]
    fn every_problem_of_one_item_is_reported() {
        let (m, errors) = read::<std::collections::BTreeMap<String, MaterialSpec>>(
            "[materials.glass]\ndesnity = 2800\nyoungs_modulus = \"5 s\"\npoisson_ratio = 0.2\ncolour = 1\n",
            "materials",
        );
        assert!(m.is_none());
        let text: Vec<String> = errors.iter().map(|e| e.to_string()).collect();
        assert_eq!(errors.len(), 4, "{text:#?}");
        assert!(text[0].contains("unknown key `colour` in [materials.glass]"), "{text:#?}");
        assert!(
            text.iter()
                .any(|t| t.contains("unknown key `desnity` in [materials.glass]; did you mean `density`?")),
            "{text:#?}"
        );
        assert!(text.iter().any(|t| t.contains("t.toml:3:")
            && t.contains("materials.glass.youngs_modulus")
            && t.contains("is a time")), "{text:#?}");
        assert!(text.iter().any(|t| t.contains("missing key `density`")), "{text:#?}");
    }

    #[test]
    fn paths_locate_lines() {
        let doc = Document::parse("[simulation]\nduration = 1\n\n[[walls]]\nname = \"a\"\n", "t").unwrap();
        assert_eq!(doc.location("simulation.duration").unwrap().line, 2);
        assert_eq!(doc.location("walls[0].name").unwrap().line, 5);
        assert_eq!(doc.location("walls[0].plane.normal").unwrap().line, 4);
    }

    #[test]
    fn syntax_errors_have_lines() {
        let e = Document::parse("[simulation]\nduration = = 1\n", "t.toml").err().unwrap();
        assert_eq!(e.errors[0].location.unwrap().line, 2);
        assert_eq!(e.errors[0].kind, ErrorKind::Syntax);
    }
}
