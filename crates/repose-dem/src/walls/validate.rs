//! Checks on constructor input, shared by the primitives.

use glam::DVec3;

use super::GeometryError;

/// `point` if all its coordinates are finite.
pub(super) fn finite_point(point: DVec3, what: &'static str) -> Result<DVec3, GeometryError> {
    if point.is_finite() {
        Ok(point)
    } else {
        Err(GeometryError::NotFinite { what })
    }
}

/// `direction` scaled to unit length, if it is finite and not zero.
pub(super) fn unit_direction(direction: DVec3, what: &'static str) -> Result<DVec3, GeometryError> {
    finite_point(direction, what)?;
    // Scale by the largest component first, so that tiny and huge inputs normalise alike.
    let largest = direction.abs().max_element();
    if largest == 0.0 {
        return Err(GeometryError::ZeroDirection { what });
    }
    Ok((direction / largest).normalize())
}

/// `value` if it is finite and > 0.
pub(super) fn positive(value: f64, what: &'static str) -> Result<f64, GeometryError> {
    if !value.is_finite() {
        Err(GeometryError::NotFinite { what })
    } else if value <= 0.0 {
        Err(GeometryError::NotPositive { what, value })
    } else {
        Ok(value)
    }
}

/// `value` if it is finite and >= 0.
pub(super) fn non_negative(value: f64, what: &'static str) -> Result<f64, GeometryError> {
    if !value.is_finite() {
        Err(GeometryError::NotFinite { what })
    } else if value < 0.0 {
        Err(GeometryError::Negative { what, value })
    } else {
        Ok(value)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_direction_normalises_tiny_and_huge_vectors() {
        for scale in [1e-300, 1.0, 1e300] {
            let n = unit_direction(DVec3::new(3.0, 0.0, 4.0) * scale, "normal").unwrap();
            assert!((n - DVec3::new(0.6, 0.0, 0.8)).length() < 1e-15);
        }
    }

    #[test]
    fn bad_input_is_refused_with_its_name() {
        assert_eq!(
            unit_direction(DVec3::ZERO, "axis"),
            Err(GeometryError::ZeroDirection { what: "axis" })
        );
        assert_eq!(
            unit_direction(DVec3::new(f64::NAN, 0.0, 1.0), "axis"),
            Err(GeometryError::NotFinite { what: "axis" })
        );
        assert_eq!(
            positive(0.0, "radius"),
            Err(GeometryError::NotPositive {
                what: "radius",
                value: 0.0
            })
        );
        assert_eq!(
            non_negative(-1.0, "radius"),
            Err(GeometryError::Negative {
                what: "radius",
                value: -1.0
            })
        );
        assert!(positive(f64::INFINITY, "length").is_err());
        let message = positive(-2.0, "disk radius").unwrap_err().to_string();
        assert_eq!(message, "the disk radius must be positive, but it is -2");
    }
}
