//! Low-level VTK XML pieces: `<DataArray>` encoding (inline base64 binary or ASCII) and XML
//! attribute escaping.

use std::fmt;
use std::io::{self, Write};

use base64::Engine as _;
use base64::engine::general_purpose::STANDARD;

use super::Encoding;
use crate::output::invalid_input;

/// A scalar type that can be stored in a VTK `DataArray`.
pub(super) trait Scalar: Copy + fmt::Display {
    /// The VTK XML `type` attribute.
    const VTK_TYPE: &'static str;
    /// Size in bytes.
    const SIZE: usize;
    /// Appends the little-endian bytes.
    fn put_le(self, out: &mut Vec<u8>);
}

macro_rules! scalar {
    ($t:ty, $name:literal) => {
        impl Scalar for $t {
            const VTK_TYPE: &'static str = $name;
            const SIZE: usize = std::mem::size_of::<$t>();
            #[inline]
            fn put_le(self, out: &mut Vec<u8>) {
                out.extend_from_slice(&self.to_le_bytes());
            }
        }
    };
}

scalar!(f64, "Float64");
scalar!(i64, "Int64");
scalar!(u32, "UInt32");
scalar!(u16, "UInt16");
scalar!(u8, "UInt8");

/// Raw bytes buffered before base64 encoding; a multiple of 3, so that encoding the stream
/// chunk by chunk gives exactly the encoding of the whole (no padding in the middle).
const CHUNK: usize = 3 * 16 * 1024;

/// The header of one `DataArray` element.
pub(super) struct Array<'n> {
    /// `Name` attribute (omitted when empty).
    pub name: &'n str,
    /// `NumberOfComponents` (written when not 1).
    pub components: usize,
    /// Write `NumberOfTuples` (needed for `FieldData` arrays).
    pub tuples_attr: bool,
}

impl<'n> Array<'n> {
    /// A named array of `components` components per tuple.
    pub fn new(name: &'n str, components: usize) -> Self {
        Array {
            name,
            components,
            tuples_attr: false,
        }
    }
}

/// Writes `DataArray` elements, reusing its buffers from one array to the next.
pub(super) struct ArrayWriter {
    encoding: Encoding,
    raw: Vec<u8>,
    text: String,
}

impl ArrayWriter {
    pub fn new(encoding: Encoding) -> Self {
        let cap = match encoding {
            Encoding::Binary => CHUNK + 16,
            Encoding::Ascii => 0,
        };
        ArrayWriter {
            encoding,
            raw: Vec::with_capacity(cap),
            text: String::with_capacity(cap / 3 * 4 + 8),
        }
    }

    /// Writes one complete `<DataArray>` element at indentation `indent` (in spaces).
    ///
    /// `count` is the number of scalar values (tuples × components) that `values` yields; it is
    /// needed up front for the binary byte-count header. A mismatch is an `InvalidInput` error.
    pub fn write<W, T, I>(
        &mut self,
        w: &mut W,
        indent: usize,
        head: &Array,
        count: usize,
        values: I,
    ) -> io::Result<()>
    where
        W: Write,
        T: Scalar,
        I: IntoIterator<Item = T>,
    {
        let format = match self.encoding {
            Encoding::Binary => "binary",
            Encoding::Ascii => "ascii",
        };
        write!(w, "{:indent$}<DataArray type=\"{}\"", "", T::VTK_TYPE)?;
        if !head.name.is_empty() {
            write!(w, " Name=\"{}\"", Escaped(head.name))?;
        }
        if head.components != 1 {
            write!(w, " NumberOfComponents=\"{}\"", head.components)?;
        }
        if head.tuples_attr {
            write!(w, " NumberOfTuples=\"{}\"", count / head.components.max(1))?;
        }
        write!(
            w,
            " format=\"{format}\">\n{:width$}",
            "",
            width = indent + 2
        )?;
        let written = match self.encoding {
            Encoding::Binary => self.write_binary(w, count, values)?,
            Encoding::Ascii => write_ascii(w, indent + 2, head.components, values)?,
        };
        if written != count {
            return Err(invalid_input(format!(
                "DataArray {:?}: {written} values given, {count} announced",
                head.name
            )));
        }
        writeln!(w, "\n{:indent$}</DataArray>", "")
    }

    /// Streams `UInt64 byte count ++ payload` through base64; returns the number of values.
    fn write_binary<W, T, I>(&mut self, w: &mut W, count: usize, values: I) -> io::Result<usize>
    where
        W: Write,
        T: Scalar,
        I: IntoIterator<Item = T>,
    {
        let bytes = count
            .checked_mul(T::SIZE)
            .ok_or_else(|| invalid_input(format!("DataArray of {count} values is too large")))?;
        self.raw.clear();
        self.raw.extend_from_slice(&(bytes as u64).to_le_bytes());
        let mut n = 0usize;
        for v in values {
            v.put_le(&mut self.raw);
            n += 1;
            if self.raw.len() >= CHUNK {
                self.flush_chunk(w, false)?;
            }
        }
        self.flush_chunk(w, true)?;
        Ok(n)
    }

    /// Encodes the buffered bytes (all of them when `last`, else a multiple of 3) and writes them.
    fn flush_chunk<W: Write>(&mut self, w: &mut W, last: bool) -> io::Result<()> {
        let take = if last {
            self.raw.len()
        } else {
            self.raw.len() - self.raw.len() % 3
        };
        self.text.clear();
        STANDARD.encode_string(&self.raw[..take], &mut self.text);
        w.write_all(self.text.as_bytes())?;
        self.raw.drain(..take);
        Ok(())
    }
}

/// Writes values as text, one tuple per line (eight per line for scalars); returns the count.
///
/// Floats use Rust's shortest round-trip representation, so ASCII files are exact as well.
fn write_ascii<W, T, I>(w: &mut W, indent: usize, components: usize, values: I) -> io::Result<usize>
where
    W: Write,
    T: Scalar,
    I: IntoIterator<Item = T>,
{
    let per_line = if components > 1 { components } else { 8 };
    let mut n = 0usize;
    for v in values {
        if n > 0 {
            if n.is_multiple_of(per_line) {
                write!(w, "\n{:indent$}", "")?;
            } else {
                w.write_all(b" ")?;
            }
        }
        write!(w, "{v}")?;
        n += 1;
    }
    Ok(n)
}

/// Displays a string with the five XML special characters escaped (for attribute values).
pub(crate) struct Escaped<'a>(pub &'a str);

impl fmt::Display for Escaped<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut rest = self.0;
        while let Some(i) = rest.find(['&', '<', '>', '"', '\'']) {
            f.write_str(&rest[..i])?;
            f.write_str(match rest.as_bytes()[i] {
                b'&' => "&amp;",
                b'<' => "&lt;",
                b'>' => "&gt;",
                b'"' => "&quot;",
                _ => "&apos;",
            })?;
            rest = &rest[i + 1..];
        }
        f.write_str(rest)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escaping() {
        assert_eq!(
            Escaped("a&b<c>\"d'").to_string(),
            "a&amp;b&lt;c&gt;&quot;d&apos;"
        );
        assert_eq!(Escaped("plain").to_string(), "plain");
    }

    #[test]
    fn chunked_base64_equals_whole() {
        // More values than one chunk, and a byte count that is not a multiple of 3.
        let n = CHUNK / 8 * 3 + 5;
        let values: Vec<f64> = (0..n).map(|i| i as f64 * 0.37 - 11.0).collect();
        let mut out = Vec::new();
        let mut aw = ArrayWriter::new(Encoding::Binary);
        aw.write(&mut out, 0, &Array::new("x", 1), n, values.iter().copied())
            .unwrap();
        let text = String::from_utf8(out).unwrap();
        let body = text.lines().nth(1).unwrap().trim();
        let mut whole = ((n * 8) as u64).to_le_bytes().to_vec();
        for v in &values {
            whole.extend_from_slice(&v.to_le_bytes());
        }
        assert_eq!(body, STANDARD.encode(&whole));
    }

    #[test]
    fn count_mismatch_is_an_error() {
        let mut out = Vec::new();
        for enc in [Encoding::Binary, Encoding::Ascii] {
            let err = ArrayWriter::new(enc)
                .write(&mut out, 0, &Array::new("x", 1), 3, [1u32, 2])
                .unwrap_err();
            assert_eq!(err.kind(), io::ErrorKind::InvalidInput);
        }
    }
}
