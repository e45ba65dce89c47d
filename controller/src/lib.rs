//! Control design and analysis for the HIL stack (pure math, no I/O).
//!
//! - [`poly`]: polynomials in q^-1;
//! - [`model`]: the CARMA/CARIMA design model (eqs 1, 13);
//! - [`design`]: UHPC through state space (eqs 15-21), the Diophantine route (eqs 6, 8),
//!   GMV/MV, GPC and PID, all in RST form ([`rst`]);
//! - [`rst_runtime`]: one RST iteration per tick with limits and anti-windup;
//! - [`indices`]: ISE, IAE, ISU, TVC and variances (eqs 33-36);
//! - [`runtime`]: the controller as processes and simulator run it.

pub mod analysis;
pub mod design;
pub mod error;
pub mod ident;
pub mod indices;
pub mod model;
pub mod poly;
pub mod rst;
pub mod rst_runtime;
pub mod runtime;

pub use error::DesignError;
pub use model::Carma;
pub use rst::RstLaw;
pub use runtime::{ControlOutput, Controller, phi_params};
