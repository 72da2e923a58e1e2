//! The controller's model mismatch (paper Sec. 5): multiplicative factors
//! from the plant's dynamic parameters to the estimate a computed-torque
//! controller uses, the same three for every model (the planar dynamics of
//! Eq. 21 and the spatial floating base). Each model applies them to its own
//! parameters ([`crate::planar::dynamics::DynamicsParams::scaled`],
//! [`crate::spatial::control::scaled_hydro`]).

use crate::error::{Error, Num, Result};

/// Multiplicative factors applied to a parameter set, to build a controller's
/// model estimate that differs from the plant (paper Sec. 5). `1` everywhere is
/// the exact model; all three are dimensionless.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelScale {
    /// Scales rigid-body masses and inertias (vehicle and links), > 0.
    pub mass: f64,
    /// Scales every added-mass term (the vehicle's matrix, the links'
    /// `C_a` and axial added mass), >= 0.
    pub added_mass: f64,
    /// Scales every drag coefficient (vehicle and links), >= 0.
    pub drag: f64,
}

impl Default for ModelScale {
    /// The exact model.
    fn default() -> Self {
        ModelScale::uniform(1.0)
    }
}

impl ModelScale {
    /// The same factor on mass, added mass and drag.
    pub fn uniform(factor: f64) -> Self {
        ModelScale {
            mass: factor,
            added_mass: factor,
            drag: factor,
        }
    }

    /// Refuse a factor that is not finite, a mass factor that is not > 0 and
    /// an added-mass or drag factor that is negative, naming the field.
    pub fn check(&self) -> Result<()> {
        for (name, v, strict) in [
            ("ModelScale::mass", self.mass, true),
            ("ModelScale::added_mass", self.added_mass, false),
            ("ModelScale::drag", self.drag, false),
        ] {
            let ok = v.is_finite() && if strict { v > 0.0 } else { v >= 0.0 };
            if !ok {
                return Err(Error::invalid(
                    name,
                    format!(
                        "must be finite and {}, got {}",
                        if strict { "> 0" } else { ">= 0" },
                        Num(v)
                    ),
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn factors_out_of_range_are_refused_by_name() {
        assert!(ModelScale::default().check().is_ok());
        assert_eq!(ModelScale::default(), ModelScale::uniform(1.0));
        let zero_fluid = ModelScale {
            added_mass: 0.0,
            drag: 0.0,
            ..ModelScale::default()
        };
        assert!(zero_fluid.check().is_ok());
        for (scale, field) in [
            (ModelScale::uniform(0.0), "ModelScale::mass"),
            (
                ModelScale {
                    added_mass: -1.0,
                    ..ModelScale::default()
                },
                "ModelScale::added_mass",
            ),
            (
                ModelScale {
                    drag: f64::NAN,
                    ..ModelScale::default()
                },
                "ModelScale::drag",
            ),
            (ModelScale::uniform(f64::INFINITY), "ModelScale::mass"),
        ] {
            let text = scale.check().unwrap_err().to_string();
            assert!(text.contains(field), "{text}");
        }
    }
}
