//! The plant side of the HIL stack: the CSTR of the paper's section 5 (eq 37), its static
//! characteristic (Fig 2), scenario events and output noise, and the emulator behind the
//! [`PlantBackend`] interface that every backend (emulator, hardware bridge) implements.
//!
//! - [`cstr`]: eq (37) as x(k) = f(x(k-1), u(k-1)), the continuous model, RK4;
//! - [`jacobian`]: linearisation and closed-form 2x2 eigenvalues;
//! - [`static_curve`](mod@static_curve): equilibria, the S-shaped static curve and its unstable branch;
//! - [`events`]: loads, noise variance and parameter changes per tick;
//! - [`noise`]: seeded Gaussian output noise;
//! - [`backend`]: the [`PlantBackend`] trait, [`Measurement`], [`PlantError`];
//! - [`emulator`]: the software CSTR;
//! - [`field`]: the hardware bridge, one tick over any field protocol ([`field::FieldLink`]);
//! - [`modbus`]: the field link to a Modbus TCP device;
//! - [`opcua`]: the field link to an OPC UA server;
//! - [`fmu`]: an FMI 2.0 / 3.0 co-simulation FMU as the plant;
//! - [`carma`]: an identified linear CARMA model (a `model.toml`) as the plant;
//! - [`watchdog`]: the actuator's guard (validation, clamp, safe state);
//! - [`process`]: the plant process's tick loop, its edges and its overrun policies;
//! - [`conformance`]: the suite every backend is held to (what the tick loop relies on).

pub mod backend;
pub mod carma;
pub mod conformance;
pub mod cstr;
pub mod emulator;
pub mod events;
pub mod field;
pub mod fmu;
pub mod jacobian;
pub mod modbus;
pub mod noise;
pub mod opcua;
pub mod process;
pub mod static_curve;
pub mod watchdog;

pub use backend::{Measurement, PlantBackend, PlantError};
pub use carma::{CarmaModel, CarmaPlant};
pub use cstr::{CstrState, arrhenius, derivative, reaction_rate, step_discrete, step_rk4};
pub use emulator::Emulator;
pub use events::EventSchedule;
pub use jacobian::{
    Eigenvalue, Mat2, continuous_jacobian, discrete_jacobian, eigenvalues, spectral_abscissa,
    spectral_radius,
};
pub use noise::OutputNoise;
pub use static_curve::{
    BOUNDARY_TOLERANCE, Equilibrium, StaticPoint, equilibria_for_input, equilibrium,
    euler_stability_limit, instability_scan_range, slope_du_dy, static_curve, static_point,
    unstable_branch,
};
