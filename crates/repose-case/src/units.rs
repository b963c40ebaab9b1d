//! Physical quantities in case files: a bare number, which is always SI, or a string with a unit
//! (`"6 mm"`, `"73.33 MPa"`, `"1227 kg/m^3"`, `"9.81 m/s^2"`, `"30 deg"`).
//!
//! Each key that takes a physical value has a type that fixes its dimension ([`Length`],
//! [`Time`], [`Pressure`], ...). A string is parsed into a number and a unit expression; the unit's
//! dimension must equal the key's, so `radius = "5 s"` is refused with a message naming the key.
//! Once parsed, a quantity holds its SI value only, and it is written back as a bare SI number.
//!
//! Unit expressions are products and quotients of unit symbols with optional integer powers,
//! read left to right: `kg/m^3`, `m/s^2`, `kg m^-3`, `N*m`, `g/cm³`, `1/s`. Symbols: `m`, `s`, `g`,
//! `Pa`, `N`, `J`, `Hz` with the prefixes `G M k c m u µ n`; and `t` (tonne), `min`, `h`, `rad`,
//! `deg`, `rev`, `rpm`.

use std::fmt;
use std::marker::PhantomData;

use serde::de::{self, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// A physical dimension as powers of mass, length, time and plane angle.
///
/// The angle is kept as a dimension of its own, so that `"30 deg"` is an angle and `"2 rad/s"` an
/// angular velocity, and neither is mistaken for a plain number.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Dimension {
    /// Power of mass [-].
    pub mass: i8,
    /// Power of length [-].
    pub length: i8,
    /// Power of time [-].
    pub time: i8,
    /// Power of plane angle [-].
    pub angle: i8,
}

impl Dimension {
    /// Builds a dimension from the powers of mass, length, time and angle.
    pub const fn new(mass: i8, length: i8, time: i8, angle: i8) -> Self {
        Self {
            mass,
            length,
            time,
            angle,
        }
    }

    /// No dimension.
    pub const NONE: Self = Self::new(0, 0, 0, 0);
    /// Length [m].
    pub const LENGTH: Self = Self::new(0, 1, 0, 0);
    /// Time [s].
    pub const TIME: Self = Self::new(0, 0, 1, 0);
    /// Mass [kg].
    pub const MASS: Self = Self::new(1, 0, 0, 0);
    /// Plane angle [rad].
    pub const ANGLE: Self = Self::new(0, 0, 0, 1);
    /// Pressure or elastic modulus [Pa].
    pub const PRESSURE: Self = Self::new(1, -1, -2, 0);
    /// Density [kg/m³].
    pub const DENSITY: Self = Self::new(1, -3, 0, 0);
    /// Velocity [m/s].
    pub const VELOCITY: Self = Self::new(0, 1, -1, 0);
    /// Acceleration [m/s²].
    pub const ACCELERATION: Self = Self::new(0, 1, -2, 0);
    /// Angular velocity [rad/s].
    pub const ANGULAR_VELOCITY: Self = Self::new(0, 0, -1, 1);
    /// Energy per unit mass [J/kg].
    pub const SPECIFIC_ENERGY: Self = Self::new(0, 2, -2, 0);
    /// Force [N].
    pub const FORCE: Self = Self::new(1, 1, -2, 0);
    /// Energy [J].
    pub const ENERGY: Self = Self::new(1, 2, -2, 0);
    /// Frequency, or a rate of events [1/s].
    pub const FREQUENCY: Self = Self::new(0, 0, -1, 0);
    /// Volume [m³].
    pub const VOLUME: Self = Self::new(0, 3, 0, 0);

    fn times(self, other: Self, power: i8) -> Option<Self> {
        Some(Self {
            mass: self.mass.checked_add(other.mass.checked_mul(power)?)?,
            length: self.length.checked_add(other.length.checked_mul(power)?)?,
            time: self.time.checked_add(other.time.checked_mul(power)?)?,
            angle: self.angle.checked_add(other.angle.checked_mul(power)?)?,
        })
    }

    /// The plain name of the dimension where it has one ("length", "pressure").
    pub fn name(self) -> Option<&'static str> {
        const NAMES: [(Dimension, &str); 15] = [
            (Dimension::NONE, "plain number"),
            (Dimension::LENGTH, "length"),
            (Dimension::TIME, "time"),
            (Dimension::MASS, "mass"),
            (Dimension::ANGLE, "angle"),
            (Dimension::PRESSURE, "pressure"),
            (Dimension::DENSITY, "density"),
            (Dimension::VELOCITY, "velocity"),
            (Dimension::ACCELERATION, "acceleration"),
            (Dimension::ANGULAR_VELOCITY, "angular velocity"),
            (Dimension::SPECIFIC_ENERGY, "energy per mass"),
            (Dimension::FORCE, "force"),
            (Dimension::ENERGY, "energy"),
            (Dimension::FREQUENCY, "rate (per second)"),
            (Dimension::VOLUME, "volume"),
        ];
        NAMES.iter().find(|(d, _)| *d == self).map(|(_, n)| *n)
    }
}

impl fmt::Display for Dimension {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(name) = self.name() {
            return f.write_str(name);
        }
        let mut parts = Vec::new();
        for (power, symbol) in [
            (self.mass, "kg"),
            (self.length, "m"),
            (self.time, "s"),
            (self.angle, "rad"),
        ] {
            match power {
                0 => {}
                1 => parts.push(symbol.to_string()),
                p => parts.push(format!("{symbol}^{p}")),
            }
        }
        write!(f, "a quantity in {}", parts.join(" "))
    }
}

/// Why a string could not be read as a quantity.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum UnitError {
    /// The string does not start with a number.
    #[error("`{text}` does not start with a number; write a number and a unit, like `{example}`")]
    NoNumber {
        /// The string given.
        text: String,
        /// An example of the expected form.
        example: &'static str,
    },
    /// The string has a number but no unit.
    #[error(
        "`{text}` has no unit; write the bare number {text} (without quotes) for SI units, or add \
         a unit, like `{example}`"
    )]
    NoUnit {
        /// The string given.
        text: String,
        /// An example of the expected form.
        example: &'static str,
    },
    /// A unit symbol is not known.
    #[error(
        "unknown unit `{unit}` in `{text}`; known units: m, s, g, Pa, N, J, Hz (with the prefixes \
         G M k c m u µ n), t, min, h, rad, deg, rev, rpm"
    )]
    UnknownUnit {
        /// The symbol not understood.
        unit: String,
        /// The string given.
        text: String,
    },
    /// The unit expression is malformed.
    #[error("cannot read the unit `{unit}` of `{text}`: {reason}")]
    Malformed {
        /// The unit expression.
        unit: String,
        /// The string given.
        text: String,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// A power written without its caret, as in `kg/m3`.
    #[error(
        "cannot read the unit `{unit}` of `{text}`: a power is written with a caret; did you mean \
         `{suggestion}`?"
    )]
    BarePower {
        /// The unit expression.
        unit: String,
        /// The string given.
        text: String,
        /// The unit with carets before its powers (`kg/m^3`).
        suggestion: String,
    },
    /// The unit has the wrong dimension for the key.
    #[error(
        "`{text}` is {found_article}{found}, but this key takes {expected_article}{expected}; write it like `{example}`, or as a bare number in {si}"
    )]
    WrongDimension {
        /// The string given.
        text: String,
        /// The dimension found.
        found: Dimension,
        /// "a " or "an " or "".
        found_article: &'static str,
        /// The dimension the key takes.
        expected: Dimension,
        /// "a " or "an " or "".
        expected_article: &'static str,
        /// An example of the expected form.
        example: &'static str,
        /// The SI unit.
        si: &'static str,
    },
    /// The value is infinite or not a number.
    #[error("`{text}` is not a finite number")]
    NotFinite {
        /// The text given.
        text: String,
    },
}

fn article(d: Dimension) -> &'static str {
    match d.name() {
        Some(n) if n.starts_with(['a', 'e', 'i', 'o', 'u']) => "an ",
        Some(_) => "a ",
        None => "",
    }
}

const PREFIXES: [(&str, f64); 9] = [
    ("G", 1e9),
    ("M", 1e6),
    ("k", 1e3),
    ("c", 1e-2),
    ("m", 1e-3),
    ("u", 1e-6),
    ("µ", 1e-6),
    ("μ", 1e-6),
    ("n", 1e-9),
];

/// Symbols that take SI prefixes: (symbol, factor to SI, dimension).
const PREFIXABLE: [(&str, f64, Dimension); 7] = [
    ("m", 1.0, Dimension::LENGTH),
    ("s", 1.0, Dimension::TIME),
    ("g", 1e-3, Dimension::MASS),
    ("Pa", 1.0, Dimension::PRESSURE),
    ("N", 1.0, Dimension::FORCE),
    ("J", 1.0, Dimension::ENERGY),
    ("Hz", 1.0, Dimension::FREQUENCY),
];

/// Symbols without prefixes. Checked first, so `min` is minutes and `h` hours.
const PLAIN: [(&str, f64, Dimension); 9] = [
    ("1", 1.0, Dimension::NONE),
    ("t", 1e3, Dimension::MASS),
    ("min", 60.0, Dimension::TIME),
    ("h", 3600.0, Dimension::TIME),
    ("rad", 1.0, Dimension::ANGLE),
    ("deg", std::f64::consts::PI / 180.0, Dimension::ANGLE),
    ("°", std::f64::consts::PI / 180.0, Dimension::ANGLE),
    ("rev", 2.0 * std::f64::consts::PI, Dimension::ANGLE),
    (
        "rpm",
        2.0 * std::f64::consts::PI / 60.0,
        Dimension::ANGULAR_VELOCITY,
    ),
];

fn symbol(sym: &str) -> Option<(f64, Dimension)> {
    if let Some(&(_, f, d)) = PLAIN.iter().find(|(s, _, _)| *s == sym) {
        return Some((f, d));
    }
    if let Some(&(_, f, d)) = PREFIXABLE.iter().find(|(s, _, _)| *s == sym) {
        return Some((f, d));
    }
    for (prefix, pf) in PREFIXES {
        if let Some(rest) = sym.strip_prefix(prefix)
            && let Some(&(_, f, d)) = PREFIXABLE.iter().find(|(s, _, _)| *s == rest)
        {
            return Some((pf * f, d));
        }
    }
    None
}

#[derive(Clone, Debug, PartialEq)]
enum Token<'a> {
    Symbol(&'a str),
    Integer(i32),
    Times,
    Divide,
    Power,
    Superscript(i32),
}

fn tokenize(unit: &str) -> Result<Vec<Token<'_>>, &'static str> {
    let mut tokens = Vec::new();
    let mut chars = unit.char_indices().peekable();
    while let Some((i, c)) = chars.next() {
        match c {
            c if c.is_whitespace() => {}
            '*' => {
                if chars.peek().map(|&(_, c)| c) == Some('*') {
                    chars.next();
                    tokens.push(Token::Power);
                } else {
                    tokens.push(Token::Times);
                }
            }
            '·' | '⋅' => tokens.push(Token::Times),
            '/' => tokens.push(Token::Divide),
            '^' => tokens.push(Token::Power),
            '²' => tokens.push(Token::Superscript(2)),
            '³' => tokens.push(Token::Superscript(3)),
            '-' | '+' | '0'..='9' => {
                let mut end = i + c.len_utf8();
                while let Some(&(j, d)) = chars.peek() {
                    if d.is_ascii_digit() {
                        end = j + 1;
                        chars.next();
                    } else {
                        break;
                    }
                }
                let n = unit[i..end]
                    .parse::<i32>()
                    .map_err(|_| "a power must be a small integer, like m^3")?;
                tokens.push(Token::Integer(n));
            }
            c if c.is_alphabetic() || c == '°' => {
                let mut end = i + c.len_utf8();
                while let Some(&(j, d)) = chars.peek() {
                    if d.is_alphabetic() {
                        end = j + d.len_utf8();
                        chars.next();
                    } else {
                        break;
                    }
                }
                tokens.push(Token::Symbol(&unit[i..end]));
            }
            _ => return Err("it has a character that is not part of a unit"),
        }
    }
    Ok(tokens)
}

/// Reads a unit expression such as `kg/m^3`; returns its factor to SI and its dimension.
///
/// `text` is the whole string the unit came from, for messages.
pub fn parse_unit(unit: &str, text: &str) -> Result<(f64, Dimension), UnitError> {
    let malformed = |reason| UnitError::Malformed {
        unit: unit.to_string(),
        text: text.to_string(),
        reason,
    };
    let tokens = tokenize(unit).map_err(malformed)?;
    let mut factor = 1.0;
    let mut dim = Dimension::NONE;
    let mut k = 0;
    let mut divide = false;
    if tokens.is_empty() {
        return Err(malformed("expected a unit symbol"));
    }
    // A leading `/` divides the number: `"2000 /s"` is `"2000 1/s"`.
    if tokens.first() == Some(&Token::Divide) {
        divide = true;
        k = 1;
    }
    loop {
        // A factor: a symbol, or the number 1 (as in `1/s`).
        let (f, d) = match tokens.get(k) {
            Some(Token::Symbol(sym)) => symbol(sym).ok_or_else(|| UnitError::UnknownUnit {
                unit: sym.to_string(),
                text: text.to_string(),
            })?,
            Some(Token::Integer(1)) => (1.0, Dimension::NONE),
            Some(_) => return Err(malformed("expected a unit symbol")),
            None => return Err(malformed("an operator has nothing after it")),
        };
        k += 1;
        // An optional power.
        let power = match tokens.get(k) {
            Some(Token::Power) => match tokens.get(k + 1) {
                Some(Token::Integer(n)) => {
                    k += 2;
                    *n
                }
                _ => return Err(malformed("a power must be an integer, like m^3")),
            },
            Some(Token::Superscript(n)) => {
                k += 1;
                *n
            }
            _ => 1,
        };
        let p = i8::try_from(if divide { -power } else { power })
            .map_err(|_| malformed("the power is too large"))?;
        factor *= f.powi(p as i32);
        dim = dim
            .times(d, p)
            .ok_or_else(|| malformed("the power is too large"))?;
        // An operator, juxtaposition (multiplication) or the end.
        match tokens.get(k) {
            None => break,
            Some(Token::Times) => {
                divide = false;
                k += 1;
            }
            Some(Token::Divide) => {
                divide = true;
                k += 1;
            }
            Some(Token::Symbol(_)) => divide = false,
            Some(Token::Integer(_)) => {
                return Err(UnitError::BarePower {
                    unit: unit.to_string(),
                    text: text.to_string(),
                    suggestion: with_carets(unit),
                });
            }
            Some(_) => return Err(malformed("expected an operator (*, /) or a unit symbol")),
        }
    }
    Ok((factor, dim))
}

/// `unit` with a caret before each power written straight after its symbol: `kg/m3` is
/// `kg/m^3`, `m2 s-1` is `m^2 s^-1`.
fn with_carets(unit: &str) -> String {
    let mut out = String::with_capacity(unit.len() + 2);
    let mut after_symbol = false;
    for c in unit.chars() {
        if after_symbol && (c.is_ascii_digit() || c == '-' || c == '+') {
            out.push('^');
        }
        after_symbol = c.is_alphabetic() || c == '°';
        out.push(c);
    }
    out
}

/// Reads a string such as `"6 mm"` into its SI value and dimension.
pub fn parse_quantity(text: &str, example: &'static str) -> Result<(f64, Dimension), UnitError> {
    let t = text.trim();
    // The longest prefix of number characters that parses as a number.
    let candidate_end = t
        .char_indices()
        .find(|&(_, c)| !(c.is_ascii_digit() || matches!(c, '.' | '+' | '-' | 'e' | 'E' | '_')))
        .map(|(i, _)| i)
        .unwrap_or(t.len());
    let mut split = None;
    for end in (1..=candidate_end).rev() {
        let s = t[..end].replace('_', "");
        if let Ok(v) = s.parse::<f64>() {
            split = Some((v, end));
            break;
        }
    }
    let (value, end) = split.ok_or_else(|| UnitError::NoNumber {
        text: text.to_string(),
        example,
    })?;
    let unit = t[end..].trim();
    if unit.is_empty() {
        return Err(UnitError::NoUnit {
            text: text.to_string(),
            example,
        });
    }
    let (factor, dim) = parse_unit(unit, text)?;
    let si = value * factor;
    if !si.is_finite() {
        return Err(UnitError::NotFinite {
            text: text.to_string(),
        });
    }
    Ok((si, dim))
}

/// The kind of a quantity: its dimension, a name and an example for messages.
pub trait Kind: Copy + fmt::Debug + PartialEq + 'static {
    /// The dimension.
    const DIMENSION: Dimension;
    /// An example of a value with a unit.
    const EXAMPLE: &'static str;
    /// The SI unit.
    const SI: &'static str;
}

/// Marker types of the quantity kinds.
pub mod kind {
    use super::{Dimension, Kind};

    macro_rules! kinds {
        ($($(#[$doc:meta])* $name:ident = $dim:ident, $example:literal, $si:literal;)*) => {$(
            $(#[$doc])*
            #[derive(Clone, Copy, Debug, PartialEq)]
            pub struct $name;
            impl Kind for $name {
                const DIMENSION: Dimension = Dimension::$dim;
                const EXAMPLE: &'static str = $example;
                const SI: &'static str = $si;
            }
        )*};
    }

    kinds! {
        /// Length [m].
        Length = LENGTH, "6 mm", "m";
        /// Time [s].
        Time = TIME, "1e-5 s", "s";
        /// Mass [kg].
        Mass = MASS, "12 g", "kg";
        /// Plane angle [rad].
        Angle = ANGLE, "30 deg", "rad";
        /// Pressure or elastic modulus [Pa].
        Pressure = PRESSURE, "73.33 MPa", "Pa";
        /// Density [kg/m³].
        Density = DENSITY, "1227 kg/m^3", "kg/m^3";
        /// Velocity [m/s].
        Velocity = VELOCITY, "0.5 m/s", "m/s";
        /// Acceleration [m/s²].
        Acceleration = ACCELERATION, "9.81 m/s^2", "m/s^2";
        /// Angular velocity [rad/s].
        AngularVelocity = ANGULAR_VELOCITY, "10 rad/s", "rad/s";
        /// Energy per unit mass [J/kg].
        SpecificEnergy = SPECIFIC_ENERGY, "1e-4 J/kg", "J/kg";
        /// Volume [m³].
        Volume = VOLUME, "450 mm^3", "m^3";
        /// A rate of events, such as particles per second [1/s].
        Rate = FREQUENCY, "2000 /s", "1/s";
    }
}

/// A physical value of kind `K`, held in SI units.
#[derive(Clone, Copy, Debug, PartialEq, PartialOrd)]
pub struct Quantity<K: Kind> {
    si: f64,
    kind: PhantomData<K>,
}

/// A length [m].
pub type Length = Quantity<kind::Length>;
/// A time [s].
pub type Time = Quantity<kind::Time>;
/// A mass [kg].
pub type Mass = Quantity<kind::Mass>;
/// A plane angle [rad].
pub type Angle = Quantity<kind::Angle>;
/// A pressure or elastic modulus [Pa].
pub type Pressure = Quantity<kind::Pressure>;
/// A density [kg/m³].
pub type Density = Quantity<kind::Density>;
/// A velocity component [m/s].
pub type Velocity = Quantity<kind::Velocity>;
/// An acceleration component [m/s²].
pub type Acceleration = Quantity<kind::Acceleration>;
/// An angular velocity component [rad/s].
pub type AngularVelocity = Quantity<kind::AngularVelocity>;
/// An energy per unit mass [J/kg].
pub type SpecificEnergy = Quantity<kind::SpecificEnergy>;
/// A volume [m³].
pub type Volume = Quantity<kind::Volume>;
/// A rate of events, such as particles per second [1/s].
pub type Rate = Quantity<kind::Rate>;

impl<K: Kind> Quantity<K> {
    /// A quantity from its SI value.
    pub const fn new(si: f64) -> Self {
        Self {
            si,
            kind: PhantomData,
        }
    }

    /// The value in SI units.
    pub const fn si(self) -> f64 {
        self.si
    }

    /// Reads a string with a unit, checking its dimension against `K`.
    pub fn parse(text: &str) -> Result<Self, UnitError> {
        let (si, dim) = parse_quantity(text, K::EXAMPLE)?;
        if dim != K::DIMENSION {
            return Err(UnitError::WrongDimension {
                text: text.to_string(),
                found: dim,
                found_article: article(dim),
                expected: K::DIMENSION,
                expected_article: article(K::DIMENSION),
                example: K::EXAMPLE,
                si: K::SI,
            });
        }
        Ok(Self::new(si))
    }
}

impl<K: Kind> Default for Quantity<K> {
    fn default() -> Self {
        Self::new(0.0)
    }
}

impl<K: Kind> Serialize for Quantity<K> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_f64(self.si)
    }
}

struct QuantityVisitor<K>(PhantomData<K>);

impl<K: Kind> QuantityVisitor<K> {
    fn finite<E: de::Error>(v: f64) -> Result<Quantity<K>, E> {
        if v.is_finite() {
            Ok(Quantity::new(v))
        } else {
            Err(E::custom(format!("{v} is not a finite number")))
        }
    }
}

impl<'de, K: Kind> Visitor<'de> for QuantityVisitor<K> {
    type Value = Quantity<K>;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = K::DIMENSION.name().unwrap_or("quantity");
        write!(
            f,
            "{}{name}: a number in {} or a string with a unit, like \"{}\"",
            article(K::DIMENSION),
            K::SI,
            K::EXAMPLE
        )
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Self::Value, E> {
        Ok(Quantity::new(v as f64))
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Self::Value, E> {
        Ok(Quantity::new(v as f64))
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Self::Value, E> {
        Self::finite(v)
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<Self::Value, E> {
        Quantity::parse(v).map_err(E::custom)
    }
}

impl<'de, K: Kind> Deserialize<'de> for Quantity<K> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(QuantityVisitor(PhantomData))
    }
}

/// The SI components of a vector of quantities.
pub fn si3<K: Kind>(v: &[Quantity<K>; 3]) -> glam::DVec3 {
    glam::DVec3::new(v[0].si(), v[1].si(), v[2].si())
}

/// A vector of quantities from SI components.
pub fn from_si3<K: Kind>(v: glam::DVec3) -> [Quantity<K>; 3] {
    [Quantity::new(v.x), Quantity::new(v.y), Quantity::new(v.z)]
}

/// A value as a case file would write it, to six significant digits: `0.9` for what arithmetic
/// made 0.8999999999999999, `2000`, `1.5e-7` (no run of zeros for a very small or large value).
/// `repose check` prints its numbers so.
#[must_use]
pub fn rounded(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let r: f64 = format!("{x:.5e}").parse().unwrap_or(x);
    if (1e-4..1e7).contains(&r.abs()) {
        format!("{r}")
    } else {
        format!("{r:e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * b.abs().max(1e-300)
    }

    #[test]
    fn reads_the_units_of_the_brief() {
        assert!(close(Length::parse("6 mm").unwrap().si(), 6e-3));
        assert!(close(Length::parse("105 mm").unwrap().si(), 0.105));
        assert!(close(Length::parse("6mm").unwrap().si(), 6e-3));
        assert!(close(Pressure::parse("73.33 MPa").unwrap().si(), 73.33e6));
        assert!(close(Time::parse("1e-5 s").unwrap().si(), 1e-5));
        assert!(close(Density::parse("1227 kg/m^3").unwrap().si(), 1227.0));
        assert!(close(Density::parse("1.227 g/cm^3").unwrap().si(), 1227.0));
        assert!(close(Density::parse("1227 kg m^-3").unwrap().si(), 1227.0));
        assert!(close(Density::parse("1227 kg/m³").unwrap().si(), 1227.0));
        assert!(close(Acceleration::parse("9.81 m/s^2").unwrap().si(), 9.81));
        assert!(close(
            Acceleration::parse("-9.81 m/s**2").unwrap().si(),
            -9.81
        ));
        assert!(close(
            Angle::parse("30 deg").unwrap().si(),
            std::f64::consts::PI / 6.0
        ));
        assert!(close(
            AngularVelocity::parse("60 rpm").unwrap().si(),
            2.0 * std::f64::consts::PI
        ));
        assert!(close(AngularVelocity::parse("2 rad/s").unwrap().si(), 2.0));
        assert!(close(Time::parse("2 min").unwrap().si(), 120.0));
        assert!(close(Time::parse("3 ms").unwrap().si(), 3e-3));
        assert!(close(Length::parse("25 µm").unwrap().si(), 25e-6));
        assert!(close(Pressure::parse("2 N/mm^2").unwrap().si(), 2e6));
        assert!(close(
            SpecificEnergy::parse("1e-4 J/kg").unwrap().si(),
            1e-4
        ));
        assert!(close(SpecificEnergy::parse("1 m^2/s^2").unwrap().si(), 1.0));
        assert!(close(Velocity::parse("3.6 km/h").unwrap().si(), 1.0));
        assert!(close(Volume::parse("450 mm^3").unwrap().si(), 450e-9));
        assert!(close(Volume::parse("0.5 cm³").unwrap().si(), 0.5e-6));
        assert!(close(Rate::parse("2000 /s").unwrap().si(), 2000.0));
        assert!(close(Rate::parse("2000/s").unwrap().si(), 2000.0));
        assert!(close(Rate::parse("2000 1/s").unwrap().si(), 2000.0));
        assert!(close(Rate::parse("60 /min").unwrap().si(), 1.0));
        assert!(close(Rate::parse("4 kHz").unwrap().si(), 4000.0));
        assert!(Rate::parse("2000 /").is_err());
        assert!(Rate::parse("2000 //s").is_err());
        assert!(close(Pressure::parse("1 kg/m/s^2").unwrap().si(), 1.0));
        assert!(close(Pressure::parse("1 N*m^-2").unwrap().si(), 1.0));
    }

    #[test]
    fn refuses_a_wrong_dimension() {
        let e = Length::parse("5 s").unwrap_err();
        assert!(matches!(e, UnitError::WrongDimension { .. }));
        let msg = e.to_string();
        assert!(msg.contains("is a time"), "{msg}");
        assert!(msg.contains("takes a length"), "{msg}");
        assert!(Velocity::parse("1 m/s^2").is_err());
        assert!(AngularVelocity::parse("1 1/s").is_err());
        assert!(AngularVelocity::parse("1 Hz").is_err());
    }

    #[test]
    fn refuses_malformed_strings() {
        assert!(matches!(
            Length::parse("mm").unwrap_err(),
            UnitError::NoNumber { .. }
        ));
        assert!(matches!(
            Length::parse("6").unwrap_err(),
            UnitError::NoUnit { .. }
        ));
        assert!(matches!(
            Length::parse("6 furlong").unwrap_err(),
            UnitError::UnknownUnit { .. }
        ));
        assert!(Length::parse("6 m/").is_err());
        assert!(Length::parse("6 m^x").is_err());
        assert!(Length::parse("6 m^999").is_err());
        assert!(Length::parse("1e400 m").is_err());
        assert!(Length::parse("").is_err());
        assert!(Length::parse("6 //m").is_err());
    }

    /// `density = "1500 kg/m3"` was refused as malformed without saying how powers are written.
    #[test]
    fn a_power_without_its_caret_is_refused_with_the_caret_form() {
        let e = Density::parse("1500 kg/m3").unwrap_err();
        let msg = e.to_string();
        assert!(matches!(e, UnitError::BarePower { .. }), "{msg}");
        assert!(msg.contains("did you mean `kg/m^3`?"), "{msg}");
        let e = Pressure::parse("1 N*m-2").unwrap_err().to_string();
        assert!(e.contains("`N*m^-2`"), "{e}");
        let e = SpecificEnergy::parse("1 m2/s2").unwrap_err().to_string();
        assert!(e.contains("`m^2/s^2`"), "{e}");
        assert!(close(Density::parse("1500 kg/m^3").unwrap().si(), 1500.0));
    }

    #[test]
    fn dimensions_print_by_name() {
        assert_eq!(Dimension::DENSITY.to_string(), "density");
        assert_eq!(Dimension::new(1, 1, 0, 0).to_string(), "a quantity in kg m");
    }
}
