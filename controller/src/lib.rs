//! Control design and analysis for the HIL stack (pure math, no I/O), and the controller
//! process as a library ([`process`]: its loop over two traits, the iceoryx2 edges beside it).
//!
//! - [`poly`]: polynomials in q^-1;
//! - [`model`]: the CARMA/CARIMA design model (eqs 1, 13);
//! - [`design`]: UHPC through state space (eqs 15-21), the Diophantine route (eqs 6, 8),
//!   GMV/MV, GPC and PID, all in RST form ([`rst`]);
//! - [`rst_runtime`]: one RST iteration per tick with limits and anti-windup;
//! - [`analysis`]: the section-4 robustness analysis, and [`diagnose`]: the conditions of a
//!   model and a law that its figures do not show (a pole on the unit circle, B(1) = 0, ...);
//! - [`indices`]: ISE, IAE, ISU, TVC and variances (eqs 33-36);
//! - [`limits`]: the largest horizons, orders and delays the design accepts;
//! - [`law`]: the scenario's law as processes and simulator step it ([`Controller`]);
//! - [`process`]: the controller process's loop, its wake strategies and its edges.

pub mod analysis;
pub mod design;
pub mod diagnose;
pub mod error;
pub mod ident;
pub mod indices;
pub mod law;
pub mod limits;
pub mod model;
pub mod poly;
pub mod process;
pub mod rst;
pub mod rst_runtime;

pub use error::DesignError;
pub use indices::PhiParams;
pub use law::{ControlOutput, Controller, phi_params};
pub use model::Carma;
pub use rst::RstLaw;
