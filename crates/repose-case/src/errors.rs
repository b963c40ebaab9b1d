//! Problems found in a case file: each names the key path, the file and line where it is, and how
//! to fix it. A case collects every problem it can find before it is refused.

use std::fmt;

/// What kind of problem a [`CaseError`] is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ErrorKind {
    /// A file could not be read.
    Io,
    /// The TOML itself is malformed.
    Syntax,
    /// A key the schema does not know (a typo, usually).
    UnknownKey,
    /// A required key is absent.
    MissingKey,
    /// A value has the wrong type, an unknown choice, or a unit of the wrong dimension.
    InvalidValue,
    /// A value outside its physical range.
    OutOfRange,
    /// A material or shape referenced by a name that is not defined.
    UnknownName,
    /// Two items share a name that must be unique.
    DuplicateName,
    /// No interaction is given for a pair of materials that can touch.
    MissingInteraction,
    /// The same pair of materials has two interactions.
    DuplicateInteraction,
    /// A wall with no geometry, two geometries, or a geometry that cannot be built.
    WallGeometry,
    /// A shape whose spheres or mass properties are unusable.
    Shape,
    /// A time step above the stability limit, or one that cannot be chosen.
    TimeStep,
    /// Two particles overlap at the start.
    Overlap,
    /// A problem inside a particle file (CSV).
    ParticleFile,
    /// A problem inside a mesh file (STL).
    MeshFile,
}

/// A line and column in a file, both counted from 1.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Location {
    /// Line, from 1.
    pub line: usize,
    /// Column in characters, from 1; `None` where only the line is known.
    pub column: Option<usize>,
}

impl Location {
    /// The location of byte `offset` in `text`.
    pub fn of_offset(text: &str, offset: usize) -> Self {
        let mut offset = offset.min(text.len());
        while !text.is_char_boundary(offset) {
            offset -= 1;
        }
        let before = &text[..offset];
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map(|i| i + 1).unwrap_or(0);
        let column = text[line_start..offset].chars().count() + 1;
        Self {
            line,
            column: Some(column),
        }
    }
}

/// The byte offsets where the lines of a text start, to locate offsets in O(log lines): a case
/// file with 20 000 problems located each by counting the newlines before it took minutes.
#[derive(Clone, Debug, Default)]
pub struct LineIndex {
    starts: Vec<usize>,
}

impl LineIndex {
    /// The index of `text`.
    pub fn new(text: &str) -> Self {
        let mut starts = vec![0];
        starts.extend(text.match_indices('\n').map(|(i, _)| i + 1));
        Self { starts }
    }

    /// The location of byte `offset` in `text` (the text this index was made of), as
    /// [`Location::of_offset`] gives it.
    pub fn locate(&self, text: &str, offset: usize) -> Location {
        let mut offset = offset.min(text.len());
        while !text.is_char_boundary(offset) {
            offset -= 1;
        }
        // The last line start at or before the offset.
        let line = self.starts.partition_point(|&s| s <= offset).max(1);
        let line_start = self.starts[line - 1];
        Location {
            line,
            column: Some(text[line_start..offset].chars().count() + 1),
        }
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.column {
            Some(c) => write!(f, "{}:{}", self.line, c),
            None => write!(f, "{}", self.line),
        }
    }
}

/// One problem in a case.
#[derive(Clone, Debug, PartialEq)]
pub struct CaseError {
    /// What kind of problem it is.
    pub kind: ErrorKind,
    /// The file the problem is in: the case file, or a particle or mesh file it names.
    pub file: String,
    /// Where in `file`, if known.
    pub location: Option<Location>,
    /// The key path in the case file, such as `materials.pellet.poisson_ratio` or
    /// `particles[3].position`; empty for the document as a whole.
    pub key: String,
    /// What is wrong.
    pub message: String,
    /// How to fix it, where there is something useful to say.
    pub hint: Option<String>,
}

impl CaseError {
    /// A problem of `kind` at `key`, without a location yet.
    pub fn new(kind: ErrorKind, key: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            kind,
            file: String::new(),
            location: None,
            key: key.into(),
            message: message.into(),
            hint: None,
        }
    }

    /// Adds a hint.
    pub fn with_hint(mut self, hint: impl Into<String>) -> Self {
        self.hint = Some(hint.into());
        self
    }
}

impl fmt::Display for CaseError {
    /// `file:line:column: key: message; hint: hint` on one line. A value quoted in it that is
    /// longer than [`MAX_QUOTED_CHARS`] is shown as an [`excerpt`], and each part is cut at
    /// [`MAX_PART_CHARS`]: a 50 MB string in a case file is not echoed whole.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if !self.file.is_empty() {
            write!(f, "{}:", shorten(&self.file))?;
        }
        if let Some(l) = &self.location {
            write!(f, "{l}:")?;
        }
        if !self.file.is_empty() || self.location.is_some() {
            f.write_str(" ")?;
        }
        if !self.key.is_empty() {
            write!(f, "{}: ", shorten(&self.key))?;
        }
        f.write_str(&shorten(&self.message))?;
        if let Some(h) = &self.hint {
            write!(f, "; hint: {}", shorten(h))?;
        }
        Ok(())
    }
}

/// Longest value quoted whole in a message (between backquotes or double quotes) [characters].
pub const MAX_QUOTED_CHARS: usize = 80;
/// Longest part (file, key, message, hint) of a printed problem [characters].
pub const MAX_PART_CHARS: usize = 2000;
/// Characters an excerpt keeps from the start of a long value.
const EXCERPT_CHARS: usize = 40;

/// The start of a long value and its length: `aaaaaaaa… (50000000 characters)`; a short value
/// whole.
pub fn excerpt(value: &str) -> String {
    if value.len() <= MAX_QUOTED_CHARS || value.chars().count() <= MAX_QUOTED_CHARS {
        return value.to_string();
    }
    let head: String = value.chars().take(EXCERPT_CHARS).collect();
    format!("{head}… ({} characters)", value.chars().count())
}

/// Characters a message quotes of an input file's content ([`file_excerpt`]).
pub const FILE_EXCERPT_CHARS: usize = 24;

/// A short, printable excerpt of text read from an input file, to quote in a message: its first
/// [`FILE_EXCERPT_CHARS`] characters with control and other invisible characters escaped
/// (`\u{1b}`), and `…` where it was cut. A path in a case file can name any file (`/etc/passwd`
/// as a mesh): a message about it says that the file is not of its kind without copying it out.
pub fn file_excerpt(text: &str) -> String {
    let mut out = String::new();
    for (k, c) in text.chars().enumerate() {
        if k == FILE_EXCERPT_CHARS {
            out.push('…');
            break;
        }
        if c.is_control()
            || matches!(c, '\u{200b}'..='\u{200f}' | '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}' | '\u{feff}')
        {
            out.extend(c.escape_unicode());
        } else {
            out.push(c);
        }
    }
    out
}

/// `text` with every quoted value longer than [`MAX_QUOTED_CHARS`] replaced by its
/// [`excerpt`], and cut at [`MAX_PART_CHARS`].
pub fn shorten(text: &str) -> std::borrow::Cow<'_, str> {
    if text.len() <= MAX_QUOTED_CHARS {
        return text.into();
    }
    let mut out = String::new();
    let mut rest = text;
    // Copy up to each opening quote, then the quoted value (shortened) with its closing quote.
    while let Some(open) = rest.find(['`', '"']) {
        let quote = rest[open..].chars().next().unwrap_or('`');
        out.push_str(&rest[..=open]);
        let after = &rest[open + 1..];
        match after.find(quote) {
            Some(close) => {
                out.push_str(&excerpt(&after[..close]));
                out.push(quote);
                rest = &after[close + 1..];
            }
            None => {
                out.push_str(&excerpt(after));
                rest = "";
            }
        }
    }
    out.push_str(rest);
    if out.chars().count() > MAX_PART_CHARS {
        let total = out.chars().count();
        out = out.chars().take(MAX_PART_CHARS).collect();
        out.push_str(&format!("… (cut: {total} characters in all)"));
    }
    out.into()
}

impl std::error::Error for CaseError {}

/// Every problem found in a case; never empty when returned as an error.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct CaseErrors {
    /// The problems, in the order of the file where they have a line.
    pub errors: Vec<CaseError>,
}

impl CaseErrors {
    /// Number of problems.
    pub fn len(&self) -> usize {
        self.errors.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.errors.is_empty()
    }

    /// The problems.
    pub fn iter(&self) -> std::slice::Iter<'_, CaseError> {
        self.errors.iter()
    }
}

impl From<CaseError> for CaseErrors {
    fn from(e: CaseError) -> Self {
        Self { errors: vec![e] }
    }
}

impl<'a> IntoIterator for &'a CaseErrors {
    type Item = &'a CaseError;
    type IntoIter = std::slice::Iter<'a, CaseError>;
    fn into_iter(self) -> Self::IntoIter {
        self.errors.iter()
    }
}

impl fmt::Display for CaseErrors {
    /// One problem per line.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, e) in self.errors.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "{e}")?;
        }
        Ok(())
    }
}

impl std::error::Error for CaseErrors {}

/// Levenshtein edit distance between two strings, by characters.
pub fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut previous = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let substitution = previous + usize::from(ca != cb);
            previous = row[j + 1];
            row[j + 1] = substitution.min(row[j] + 1).min(previous + 1);
        }
    }
    row[b.len()]
}

/// The candidate nearest to `word` by edit distance, if it is near enough to be a likely typo
/// (at most a third of the longer word's length, and at least 1 edit allowed).
pub fn nearest<'a>(word: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    // A word far longer than any key is no typo of one, and the distance costs its length times
    // each candidate's: a 50 MB value would take seconds.
    if word.len() > MAX_QUOTED_CHARS {
        return None;
    }
    let mut best: Option<(usize, &str)> = None;
    for c in candidates {
        let d = edit_distance(word, c);
        if best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, c));
        }
    }
    let (d, c) = best?;
    let limit = (word.chars().count().max(c.chars().count()) / 3).max(1);
    // A word that differs only in case or separators is always a typo.
    let normal = |s: &str| s.to_lowercase().replace(['-', '_', ' '], "");
    (d <= limit || normal(word) == normal(c)).then_some(c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edit_distance_counts_edits() {
        assert_eq!(edit_distance("desnity", "density"), 2);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
    }

    #[test]
    fn nearest_suggests_typos_only() {
        let keys = ["density", "youngs_modulus", "poisson_ratio"];
        assert_eq!(nearest("desnity", keys), Some("density"));
        assert_eq!(nearest("young_modulus", keys), Some("youngs_modulus"));
        assert_eq!(nearest("colour", keys), None);
    }

    #[test]
    fn locations_count_lines_and_characters() {
        let t = "a = 1\nbé = 2\n";
        assert_eq!(
            Location::of_offset(t, 0),
            Location {
                line: 1,
                column: Some(1)
            }
        );
        let at = t.find("= 2").unwrap();
        assert_eq!(
            Location::of_offset(t, at),
            Location {
                line: 2,
                column: Some(4)
            }
        );
    }

    #[test]
    fn long_values_are_quoted_as_excerpts() {
        // A 5 MB choice: today's message would hold it whole (the issue saw 50 MB echoed).
        let value = "x".repeat(5_000_000);
        let mut e = CaseError::new(
            ErrorKind::InvalidValue,
            format!("materials.\"{value}\".density"),
            format!("`{value}` is not a choice for `tangential`"),
        )
        .with_hint(format!("the choices are: \"{value}"));
        e.file = "c.toml".into();
        let text = e.to_string();
        assert!(text.len() < 1000, "{} bytes", text.len());
        assert!(text.contains("xxxxxxxx… (5000000 characters)`"), "{text}");
        assert!(text.contains("is not a choice for `tangential`"), "{text}");
        assert!(text.starts_with("c.toml: materials.\"xxx"), "{text}");
        // Unquoted, a long message is cut.
        let e = CaseError::new(ErrorKind::InvalidValue, "k", "y".repeat(10_000));
        assert!(e.to_string().len() < MAX_PART_CHARS + 100);
        assert!(e.to_string().ends_with("(cut: 10000 characters in all)"));
        // Short ones are untouched.
        let e = CaseError::new(ErrorKind::InvalidValue, "k", "`abc` and \"d\" are fine");
        assert_eq!(e.to_string(), "k: `abc` and \"d\" are fine");
        // And a long word gets no suggestion, at once.
        let t = std::time::Instant::now();
        assert_eq!(nearest(&value, ["density"]), None);
        assert!(t.elapsed().as_secs_f64() < 0.5);
    }

    #[test]
    fn the_line_index_locates_as_counting_does() {
        let t = "a = 1\nbé = 2\n\n[x]\ny = \"é\"";
        let index = LineIndex::new(t);
        for offset in 0..=t.len() + 2 {
            assert_eq!(
                index.locate(t, offset),
                Location::of_offset(t, offset),
                "{offset}"
            );
        }
    }

    #[test]
    fn errors_print_one_per_line() {
        let mut a = CaseError::new(ErrorKind::OutOfRange, "materials.glass.density", "is 0");
        a.file = "c.toml".into();
        a.location = Some(Location {
            line: 3,
            column: Some(1),
        });
        let b = CaseError::new(ErrorKind::MissingKey, "simulation", "missing").with_hint("add it");
        let all = CaseErrors { errors: vec![a, b] };
        assert_eq!(
            all.to_string(),
            "c.toml:3:1: materials.glass.density: is 0\nsimulation: missing; hint: add it"
        );
    }
}
