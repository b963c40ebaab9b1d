//! Key paths into a case file, and setting a value at one.
//!
//! A path is dotted keys, each optionally followed by a selector in brackets:
//!
//! - `experiment.funnel_repose.drop_height` — nested tables;
//! - `interactions[pellet,steel].sliding_friction` — the `[[interactions]]` entry whose
//!   `materials` are {pellet, steel}, in either order;
//! - `particles[0].velocity` — an array entry by index, from 0.
//!
//! Every table and entry on the way must exist in the case (a missing one is an error naming
//! it); the last key may be absent, so that a key left at its default can be swept (a misspelt
//! last key is then refused by the case schema, which suggests the nearest known key).

use std::fmt;

/// A selector after a key.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Selector {
    /// `[3]`: the entry at this index
    Index(usize),
    /// `[a,b]`: the entry whose `materials` are these two, in either order
    Pair(String, String),
}

/// One step of a path.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Segment {
    /// The key
    pub key: String,
    /// Its selector, if any
    pub selector: Option<Selector>,
}

/// A parsed key path.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct KeyPath {
    text: String,
    segments: Vec<Segment>,
}

impl fmt::Display for KeyPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.text)
    }
}

fn valid_key(k: &str) -> bool {
    !k.is_empty()
        && k.chars()
            .all(|c| c.is_alphanumeric() || c == '_' || c == '-')
}

impl KeyPath {
    /// Parses `text`.
    pub fn parse(text: &str) -> Result<KeyPath, String> {
        let mut segments = Vec::new();
        let mut rest = text.trim();
        if rest.is_empty() {
            return Err("the path is empty".into());
        }
        loop {
            let end = rest.find(['.', '[']).unwrap_or(rest.len());
            let key = &rest[..end];
            if !valid_key(key) {
                return Err(format!(
                    "'{text}': '{key}' is not a key (letters, digits, _ and -)"
                ));
            }
            rest = &rest[end..];
            let mut selector = None;
            if let Some(after) = rest.strip_prefix('[') {
                let close = after
                    .find(']')
                    .ok_or_else(|| format!("'{text}': a '[' is not closed"))?;
                let inside = after[..close].trim();
                selector = Some(if let Ok(i) = inside.parse::<usize>() {
                    Selector::Index(i)
                } else {
                    let parts: Vec<&str> = inside.split(',').map(str::trim).collect();
                    match parts.as_slice() {
                        [a, b] if valid_key(a) && valid_key(b) => {
                            Selector::Pair(a.to_string(), b.to_string())
                        }
                        _ => {
                            return Err(format!(
                                "'{text}': [{inside}] is neither an index [0] nor a pair of names [a,b]"
                            ));
                        }
                    }
                });
                rest = &after[close + 1..];
            }
            segments.push(Segment {
                key: key.to_string(),
                selector,
            });
            if rest.is_empty() {
                break;
            }
            rest = rest
                .strip_prefix('.')
                .ok_or_else(|| format!("'{text}': expected '.' after ']'"))?;
        }
        Ok(KeyPath {
            text: text.trim().to_string(),
            segments,
        })
    }

    /// The path as written.
    pub fn text(&self) -> &str {
        &self.text
    }

    /// The steps.
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// The last key (`drop_height` of `experiment.funnel_repose.drop_height`).
    pub fn last_key(&self) -> &str {
        self.segments.last().map_or("", |s| s.key.as_str())
    }

    /// Whether this path and `other` write the same place of a case: the same key (pairs of
    /// materials in either order), or one a table or an array the other writes into
    /// (`experiment.funnel_repose` and `experiment.funnel_repose.drop_height`; `particles` and
    /// `particles[0].velocity`).
    pub fn overlaps(&self, other: &KeyPath) -> bool {
        let n = self.segments.len().min(other.segments.len());
        for (i, (a, b)) in self.segments.iter().zip(&other.segments).enumerate() {
            if a.key != b.key {
                return false;
            }
            // The shorter path's last key without a selector is written whole.
            let whole = i + 1 == n
                && ((self.segments.len() == n && a.selector.is_none())
                    || (other.segments.len() == n && b.selector.is_none()));
            if whole {
                return true;
            }
            let same = match (&a.selector, &b.selector) {
                (None, None) => true,
                (Some(Selector::Index(x)), Some(Selector::Index(y))) => x == y,
                (Some(Selector::Pair(a1, a2)), Some(Selector::Pair(b1, b2))) => {
                    (a1 == b1 && a2 == b2) || (a1 == b2 && a2 == b1)
                }
                _ => false,
            };
            if !same {
                return false;
            }
        }
        true
    }

    /// Sets `value` at this path in `table`.
    pub fn set(&self, table: &mut toml::Table, value: toml::Value) -> Result<(), String> {
        let mut current = table;
        let mut walked = String::new();
        let n = self.segments.len();
        for (i, seg) in self.segments.iter().enumerate() {
            let last = i + 1 == n;
            let here = if walked.is_empty() {
                seg.key.clone()
            } else {
                format!("{walked}.{}", seg.key)
            };
            if last && seg.selector.is_none() {
                current.insert(seg.key.clone(), value);
                return Ok(());
            }
            let missing = || {
                format!(
                    "the case has no {} (setting {})",
                    if walked.is_empty() {
                        format!("[{}] table", seg.key)
                    } else {
                        format!("key {} in {walked}", seg.key)
                    },
                    self.text
                )
            };
            let entry = current.get_mut(&seg.key).ok_or_else(missing)?;
            let entry = match &seg.selector {
                None => entry,
                Some(selector) => {
                    let array = entry
                        .as_array_mut()
                        .ok_or_else(|| format!("{here} is not an array (setting {})", self.text))?;
                    let index = find(array, selector).map_err(|e| format!("{here}{e}"))?;
                    if last {
                        array[index] = value;
                        return Ok(());
                    }
                    &mut array[index]
                }
            };
            let label = match &seg.selector {
                None => here.clone(),
                Some(Selector::Index(i)) => format!("{here}[{i}]"),
                Some(Selector::Pair(a, b)) => format!("{here}[{a},{b}]"),
            };
            current = entry.as_table_mut().ok_or_else(|| {
                format!(
                    "{label} is a value, not a table, so {} cannot be set",
                    self.text
                )
            })?;
            walked = label;
        }
        Ok(())
    }
}

/// The index of the entry of `array` that `selector` names.
fn find(array: &[toml::Value], selector: &Selector) -> Result<usize, String> {
    match selector {
        Selector::Index(i) => {
            if *i < array.len() {
                Ok(*i)
            } else {
                Err(format!(
                    " has {} entries, so there is no [{i}] (indices start at 0)",
                    array.len()
                ))
            }
        }
        Selector::Pair(a, b) => {
            let pair_of = |v: &toml::Value| -> Option<(String, String)> {
                let m = v.as_table()?.get("materials")?.as_array()?;
                match m.as_slice() {
                    [x, y] => Some((x.as_str()?.to_string(), y.as_str()?.to_string())),
                    _ => None,
                }
            };
            let found = array.iter().position(|v| {
                pair_of(v).is_some_and(|(x, y)| (x == *a && y == *b) || (x == *b && y == *a))
            });
            found.ok_or_else(|| {
                let known: Vec<String> = array
                    .iter()
                    .filter_map(pair_of)
                    .map(|(x, y)| format!("[{x},{y}]"))
                    .collect();
                format!(
                    " has no entry with materials {{{a}, {b}}}; it has {}",
                    if known.is_empty() {
                        "none with two materials".to_string()
                    } else {
                        known.join(", ")
                    }
                )
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_that_write_one_place_overlap() {
        let p = |t: &str| KeyPath::parse(t).unwrap();
        let overlap = |a: &str, b: &str| p(a).overlaps(&p(b)) && p(b).overlaps(&p(a));
        assert!(overlap("a.b", "a.b"));
        assert!(overlap(
            "interactions[x,y].restitution",
            "interactions[y,x].restitution"
        ));
        assert!(overlap(
            "experiment.funnel",
            "experiment.funnel.drop_height"
        ));
        assert!(overlap("particles", "particles[0].velocity"));
        assert!(overlap("particles[0]", "particles[0].velocity"));
        assert!(!overlap("particles[0].velocity", "particles[1].velocity"));
        assert!(!overlap(
            "interactions[x,y].restitution",
            "interactions[x,x].restitution"
        ));
        assert!(!overlap(
            "interactions[x,y].restitution",
            "interactions[x,y].sliding_friction"
        ));
        assert!(!overlap("a.b", "a.c"));
    }

    const CASE: &str = r#"
[simulation]
duration = 0.1
[[interactions]]
materials = ["pellet", "pellet"]
sliding_friction = 0.49
[[interactions]]
materials = ["pellet", "steel"]
sliding_friction = 0.2
[experiment.funnel_repose]
drop_height = "105 mm"
[[particles]]
position = [0, 0, 0]
"#;

    fn case() -> toml::Table {
        toml::from_str(CASE).unwrap()
    }

    #[test]
    fn parses_paths_with_selectors() {
        let p = KeyPath::parse("interactions[steel, pellet].sliding_friction").unwrap();
        assert_eq!(p.segments().len(), 2);
        assert_eq!(
            p.segments()[0].selector,
            Some(Selector::Pair("steel".into(), "pellet".into()))
        );
        assert_eq!(p.last_key(), "sliding_friction");
        let p = KeyPath::parse("particles[0].velocity").unwrap();
        assert_eq!(p.segments()[0].selector, Some(Selector::Index(0)));
        for bad in ["", "a..b", "a[b", "a[x].", "a[1]b", "a[x,y,z].c", "a b"] {
            assert!(KeyPath::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn sets_nested_keys_and_pairs_in_either_order() {
        let mut t = case();
        KeyPath::parse("experiment.funnel_repose.drop_height")
            .unwrap()
            .set(&mut t, toml::Value::String("60 mm".into()))
            .unwrap();
        KeyPath::parse("interactions[steel,pellet].sliding_friction")
            .unwrap()
            .set(&mut t, toml::Value::Float(0.3))
            .unwrap();
        // A key the case leaves at its default may be set.
        KeyPath::parse("interactions[pellet,pellet].rolling_friction")
            .unwrap()
            .set(&mut t, toml::Value::Float(0.02))
            .unwrap();
        KeyPath::parse("simulation.seed")
            .unwrap()
            .set(&mut t, toml::Value::Integer(7))
            .unwrap();
        let i = t["interactions"].as_array().unwrap();
        assert_eq!(i[1]["sliding_friction"].as_float(), Some(0.3));
        assert_eq!(i[0]["sliding_friction"].as_float(), Some(0.49));
        assert_eq!(i[0]["rolling_friction"].as_float(), Some(0.02));
        assert_eq!(
            t["experiment"]["funnel_repose"]["drop_height"].as_str(),
            Some("60 mm")
        );
        assert_eq!(t["simulation"]["seed"].as_integer(), Some(7));
        // The patched table is still a case file.
        let text = toml::to_string(&t).unwrap();
        let back: toml::Table = toml::from_str(&text).unwrap();
        assert_eq!(back, t);
    }

    #[test]
    fn missing_paths_are_errors_naming_them() {
        let mut t = case();
        let set = |t: &mut toml::Table, p: &str| {
            KeyPath::parse(p)
                .unwrap()
                .set(t, toml::Value::Float(1.0))
                .unwrap_err()
        };
        let e = set(&mut t, "experiment.funnel_rep.drop_height");
        assert!(
            e.contains("funnel_rep") && e.contains("in experiment"),
            "{e}"
        );
        let e = set(&mut t, "contact.rolling");
        assert!(e.contains("[contact] table"), "{e}");
        let e = set(&mut t, "interactions[pellet,glass].sliding_friction");
        assert!(
            e.contains("{pellet, glass}") && e.contains("[pellet,steel]"),
            "{e}"
        );
        let e = set(&mut t, "particles[3].velocity");
        assert!(e.contains("1 entries"), "{e}");
        let e = set(&mut t, "simulation.duration.x");
        assert!(e.contains("not a table"), "{e}");
        let e = set(&mut t, "simulation[0].duration");
        assert!(e.contains("not an array"), "{e}");
    }
}
