//! The CARMA/CARIMA design model `A y = q^-d B u + C ξ` (paper eq 1; incremental eq 13).

use crate::DesignError;
use crate::poly::Poly;
use hil_common::scenario::ModelSpec;

/// A validated design model.
#[derive(Debug, Clone, PartialEq)]
pub struct Carma {
    /// A(q^-1), monic.
    pub a: Poly,
    /// B(q^-1).
    pub b: Poly,
    /// C(q^-1), monic, roots strictly inside the unit circle.
    pub c: Poly,
    /// Delay d >= 1, samples.
    pub d: usize,
    /// CARIMA (eq 13): the law computes Δu and the design uses ΔA.
    pub incremental: bool,
}

impl Carma {
    /// The paper's identified CSTR model (section 5, Ts = 0.3 s), incremental.
    pub fn paper() -> Self {
        Self::from_spec(&ModelSpec::default()).expect("the paper's model is valid")
    }

    /// Validate a model spec: monic A and C, B not zero, d >= 1, orders and delay within
    /// [`crate::limits`], C stable (the MVP of eq 11 divides by C, so a C with a root on or
    /// outside the unit circle is refused).
    pub fn from_spec(spec: &ModelSpec) -> Result<Self, DesignError> {
        // The sizes first, as `DesignError::TooLarge` (the spec's own validation refuses
        // them too, as a configuration error).
        crate::limits::check_model(spec.a.len(), spec.b.len(), spec.c.len(), spec.d)?;
        spec.validate("model")
            .map_err(|e| DesignError::new(e.to_string()))?;
        let c = Poly::new(spec.c.clone());
        let rho = c.spectral_radius();
        if rho >= 1.0 {
            return Err(DesignError::field(
                "model.c",
                format!("{:?}", spec.c),
                format!(
                    "C(q^-1) has a root of magnitude {rho:.6} on or outside the unit circle; the predictor of eq (11) would be unstable"
                ),
            ));
        }
        Ok(Self {
            a: Poly::new(spec.a.clone()),
            b: Poly::new(spec.b.clone()),
            c,
            d: spec.d,
            incremental: spec.incremental,
        })
    }

    /// The A polynomial the design works with: ΔA for CARIMA (eq 13), A otherwise.
    pub fn design_a(&self) -> Poly {
        if self.incremental {
            &Poly::delta() * &self.a
        } else {
            self.a.clone()
        }
    }

    /// The same model with C = 1 (the CAR/CARIMA model GPC is designed on).
    pub fn with_unit_c(&self) -> Self {
        Self {
            c: Poly::one(),
            ..self.clone()
        }
    }
}
