//! Generalized predictive control (Clarke, Mohtadi, Tuffs 1987) on the CARIMA model with
//! C = 1, in RST form, as the paper's comparison law.
//!
//! Predictions j = 1 … Ny with N1 = 1 (a delay d > 1 is folded into B' = q^-(d−1) B, so
//! the first d − 1 rows of G are zero); control horizon Nu <= Ny; cost
//! Σ_j (ŷ(k+j) − y_r(k+j))² + λ Σ_i Δu(k+i−1)². With 1 = E_j ΔA + q^-j F_j and
//! E_j B' = G_j + q^-j Γ_j:
//!
//! ŷ(k+j) = G_j Δu(k+j−1) + Γ_j Δu(k−1) + F_j y(k),
//!
//! and with K the first row of (GᵀG + λI)^-1 Gᵀ the receding-horizon law is
//! Δu(k) = Σ_j K_j (y_r(k+j) − F_j y(k) − Γ_j Δu(k−1)), i.e.
//! R = 1 + q^-1 Σ K_j Γ_j, S = Σ K_j F_j, T = [K_1 … K_Ny] on y_r(k+1 … k+Ny).

use crate::DesignError;
use crate::limits;
use crate::model::Carma;
use crate::poly::Poly;
use crate::rst::{ReferenceForm, RstLaw};
use hil_common::scenario::LawKind;
use nalgebra::{DMatrix, DVector};

/// Design GPC with horizons `ny`, `nu` (<= ny) and weighting `lambda` >= 0.
///
/// Ny and Ny·Nu are bounded by [`limits::MAX_GPC_NY`] and [`limits::MAX_GPC_NY_NU`] (G is
/// Ny×Nu), the model by [`limits::check_model`].
pub fn design_gpc(model: &Carma, ny: usize, nu: usize, lambda: f64) -> Result<RstLaw, DesignError> {
    limits::check_carma(model)?;
    if ny < model.d {
        return Err(DesignError::field(
            "controller.ny",
            ny,
            format!("the horizon must be >= the delay d = {}", model.d),
        ));
    }
    if nu == 0 || nu > ny {
        return Err(DesignError::field(
            "controller.nu",
            nu,
            format!("must satisfy 1 <= Nu <= Ny = {ny}"),
        ));
    }
    limits::check_gpc_horizons(ny, nu, false)?;
    if !model.incremental {
        return Err(DesignError::field(
            "model.incremental",
            false,
            "GPC is designed on the CARIMA model (incremental = true)",
        ));
    }
    let da = model.with_unit_c().design_a();
    let bp = model.b.shifted(model.d - 1);
    let g = bp.series_div(&da, ny); // step-response coefficients g_0 … g_{Ny−1}
    let nf = da.degree(); // F_j has deg ΔA − 1 + 1 = na + 1 coefficients
    let nb = bp.degree(); // Γ_j has nb coefficients

    // F_j by the recursion F_j = q (F_{j−1} − f_{j−1,0} ΔA); e_{j−1} = f_{j−1,0}.
    let mut fj = vec![0.0; nf];
    fj[0] = 1.0;
    let mut e = Vec::with_capacity(ny);
    let mut f_rows = Vec::with_capacity(ny);
    let mut gamma_rows = Vec::with_capacity(ny);
    for j in 1..=ny {
        let f0 = fj[0];
        e.push(f0);
        let next: Vec<f64> = (0..nf)
            .map(|i| fj.get(i + 1).copied().unwrap_or(0.0) - f0 * da.coeff(i + 1))
            .collect();
        fj = next;
        f_rows.push(fj.clone());
        // Γ_j,m = (E_j B')_{j+m} = Σ_{i = j+m−nb}^{j−1} e_i b'_{j+m−i}, m = 0 … nb−1.
        let gam: Vec<f64> = (0..nb)
            .map(|m| {
                let lo = (j + m).saturating_sub(nb);
                (lo..j).map(|i| e[i] * bp.coeff(j + m - i)).sum()
            })
            .collect();
        gamma_rows.push(gam);
    }

    // K = first row of (GᵀG + λI)^-1 Gᵀ = (G z)ᵀ with (GᵀG + λI) z = e_1.
    let gm = DMatrix::from_fn(ny, nu, |r, c| if r >= c { g[r - c] } else { 0.0 });
    let mut m = gm.transpose() * &gm;
    for i in 0..nu {
        m[(i, i)] += lambda;
    }
    let chol = m.cholesky().ok_or_else(|| {
        DesignError::field(
            "controller.lambda",
            lambda,
            format!("GᵀG + λI is singular for Ny = {ny}, Nu = {nu}: use λ > 0 or Nu <= Ny − d + 1"),
        )
    })?;
    let mut e1 = DVector::zeros(nu);
    e1[0] = 1.0;
    let z = chol.solve(&e1);
    let k = &gm * z;

    let mut s = vec![0.0; nf];
    let mut rg = vec![0.0; nb];
    for j in 0..ny {
        for (i, v) in f_rows[j].iter().enumerate() {
            s[i] += k[j] * v;
        }
        for (i, v) in gamma_rows[j].iter().enumerate() {
            rg[i] += k[j] * v;
        }
    }
    let r = &Poly::one() + &Poly::new(rg).shifted(1);
    Ok(RstLaw {
        law: LawKind::Gpc,
        ny,
        nu,
        lambda,
        d: model.d,
        incremental: true,
        r: r.clone(),
        r_full: r,
        s: Poly::new(s),
        t: Poly::new(k.iter().copied().collect::<Vec<_>>()),
        reference: ReferenceForm::Preview,
        pid: None,
    })
}
