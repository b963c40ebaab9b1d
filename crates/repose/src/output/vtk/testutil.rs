//! A tiny reader for the XML the writers produce, for tests only: tag balance, elements with
//! attributes, and `DataArray` decoding (base64 binary with a UInt64 header, or ASCII).

use base64::Engine as _;
use base64::engine::general_purpose::STANDARD;

/// An element: its attributes and, unless self-closing, the text up to its closing tag.
#[derive(Debug)]
pub struct Element {
    pub attrs: Vec<(String, String)>,
    pub body: Option<String>,
}

impl Element {
    /// The attribute value, panicking (in a test) if absent.
    pub fn attr(&self, key: &str) -> &str {
        self.get(key)
            .unwrap_or_else(|| panic!("attribute {key} missing in {:?}", self.attrs))
    }

    pub fn get(&self, key: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }
}

/// Checks that every opened tag is closed in order, that there is exactly one root element,
/// that attributes are quoted in pairs and that there is no stray `>` or text outside the root.
pub fn check_balanced(xml: &str) -> Result<(), String> {
    let mut stack: Vec<&str> = Vec::new();
    let mut roots = 0;
    let mut i = 0;
    while let Some(off) = xml[i..].find('<') {
        let start = i + off;
        let text = &xml[i..start];
        if text.contains('>') || (stack.is_empty() && !text.trim().is_empty()) {
            return Err(format!("stray text {text:?} before byte {start}"));
        }
        let end = start
            + xml[start..]
                .find('>')
                .ok_or_else(|| format!("unterminated tag at byte {start}"))?;
        let tag = &xml[start + 1..end];
        if !tag.matches('"').count().is_multiple_of(2) {
            return Err(format!("unbalanced quotes in <{tag}>"));
        }
        if tag.starts_with('?') {
            if !tag.ends_with('?') || start != 0 {
                return Err(format!("bad declaration <{tag}>"));
            }
        } else if let Some(name) = tag.strip_prefix('/') {
            match stack.pop() {
                Some(open) if open == name.trim() => {}
                other => return Err(format!("</{name}> closes {other:?}")),
            }
        } else {
            let name = tag.split_whitespace().next().unwrap_or("");
            let name = name.trim_end_matches('/');
            if name.is_empty() {
                return Err(format!("empty tag at byte {start}"));
            }
            if stack.is_empty() {
                roots += 1;
            }
            if !tag.ends_with('/') {
                stack.push(name);
            }
        }
        i = end + 1;
    }
    if !xml[i..].trim().is_empty() {
        return Err("trailing text after the root".into());
    }
    if !stack.is_empty() {
        return Err(format!("unclosed tags {stack:?}"));
    }
    if roots != 1 {
        return Err(format!("{roots} root elements"));
    }
    Ok(())
}

/// All `<tag ...>` elements, in document order (their bodies must not nest the same tag).
pub fn elements(xml: &str, tag: &str) -> Vec<Element> {
    let open = format!("<{tag}");
    let close = format!("</{tag}>");
    let mut out = Vec::new();
    let mut i = 0;
    while let Some(off) = xml[i..].find(&open) {
        let start = i + off + open.len();
        let next = xml[start..].chars().next();
        if !matches!(next, Some(c) if c.is_whitespace() || c == '>' || c == '/') {
            i = start;
            continue;
        }
        let end = start + xml[start..].find('>').expect("tag end");
        let inner = &xml[start..end];
        let self_closing = inner.ends_with('/');
        let attrs = parse_attrs(inner.trim_end_matches('/'));
        let body = if self_closing {
            i = end + 1;
            None
        } else {
            let stop = end + 1 + xml[end + 1..].find(&close).expect("closing tag");
            i = stop + close.len();
            Some(xml[end + 1..stop].to_string())
        };
        out.push(Element { attrs, body });
    }
    out
}

/// The unique element `tag` whose `Name` is `name`.
pub fn named<'e>(els: &'e [Element], name: &str) -> &'e Element {
    let found: Vec<&Element> = els.iter().filter(|e| e.get("Name") == Some(name)).collect();
    assert_eq!(
        found.len(),
        1,
        "DataArray {name} found {} times",
        found.len()
    );
    found[0]
}

fn parse_attrs(s: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut rest = s.trim_start();
    while let Some(eq) = rest.find('=') {
        let key = rest[..eq].trim().to_string();
        let after = rest[eq + 1..].trim_start();
        assert!(after.starts_with('"'), "unquoted attribute {key}");
        let close = after[1..].find('"').expect("closing quote") + 1;
        out.push((key, unescape(&after[1..close])));
        rest = after[close + 1..].trim_start();
    }
    assert!(rest.is_empty(), "junk in tag: {rest:?}");
    out
}

fn unescape(s: &str) -> String {
    s.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&apos;", "'")
        .replace("&amp;", "&")
}

/// A scalar that a test can decode from a `DataArray`.
pub trait TestScalar: Sized + std::str::FromStr<Err: std::fmt::Debug> {
    const VTK_TYPE: &'static str;
    const SIZE: usize;
    fn from_le(b: &[u8]) -> Self;
}

macro_rules! test_scalar {
    ($t:ty, $name:literal) => {
        impl TestScalar for $t {
            const VTK_TYPE: &'static str = $name;
            const SIZE: usize = std::mem::size_of::<$t>();
            fn from_le(b: &[u8]) -> Self {
                <$t>::from_le_bytes(b.try_into().unwrap())
            }
        }
    };
}

test_scalar!(f64, "Float64");
test_scalar!(i64, "Int64");
test_scalar!(u32, "UInt32");
test_scalar!(u16, "UInt16");
test_scalar!(u8, "UInt8");

/// Decodes a `DataArray`, checking its `type` and, for binary, the UInt64 byte-count header.
pub fn decode<T: TestScalar>(el: &Element) -> Vec<T> {
    assert_eq!(el.attr("type"), T::VTK_TYPE, "type of {:?}", el.get("Name"));
    let body = el.body.as_deref().expect("DataArray body");
    match el.attr("format") {
        "binary" => {
            let bytes = STANDARD.decode(body.trim()).expect("valid base64");
            assert!(bytes.len() >= 8, "missing header");
            let (head, payload) = bytes.split_at(8);
            let declared = u64::from_le_bytes(head.try_into().unwrap());
            assert_eq!(declared as usize, payload.len(), "byte-count header");
            assert!(payload.len().is_multiple_of(T::SIZE));
            payload.chunks_exact(T::SIZE).map(T::from_le).collect()
        }
        "ascii" => body
            .split_whitespace()
            .map(|s| s.parse().expect("number"))
            .collect(),
        other => panic!("unknown format {other}"),
    }
}
