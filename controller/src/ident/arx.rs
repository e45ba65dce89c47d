//! Batch least squares of the ARX model A y = q^-d B u + ξ (C = 1): the baseline ELS is
//! compared with. On C-coloured noise its A and B are biased, because the equation error
//! C ξ is correlated with the past outputs in the regressor.

use super::{IdentError, Identified, Orders, check_data};
use nalgebra::{DMatrix, DVector};

/// Fit A and B by least squares (SVD solve of the regression).
pub fn arx(u: &[f64], y: &[f64], na: usize, nb: usize, d: usize) -> Result<Identified, IdentError> {
    let orders = Orders { na, nb, nc: 0, d };
    check_data(u, y, orders)?;
    let n = orders.n_params();
    let lag = orders.lag();
    let rows = y.len() - lag;
    let phi = DMatrix::from_fn(rows, n, |r, c| {
        let k = r + lag;
        if c < na {
            -y[k - 1 - c]
        } else {
            u[k - d - (c - na)]
        }
    });
    let target = DVector::from_fn(rows, |r, _| y[r + lag]);
    let svd = phi.clone().svd(true, true);
    let theta = svd
        .solve(&target, 1e-12)
        .map_err(|_| IdentError::ConstantInput { variance: 0.0 })?;
    let resid = &target - &phi * &theta;
    let sigma2 = resid.norm_squared() / (rows - n).max(1) as f64;
    let cov = (phi.transpose() * &phi)
        .try_inverse()
        .unwrap_or_else(|| DMatrix::zeros(n, n));
    let var = (0..n).map(|i| sigma2 * cov[(i, i)]).collect();
    Ok(Identified::from_theta(
        orders,
        theta.as_slice(),
        sigma2,
        var,
    ))
}
