//! Upper bounds on the sizes of a scenario's model and horizons (`[model]`, `controller.ny`,
//! `controller.nu`), checked when the scenario is read, so that no process sizes anything
//! from a value past them. The design (`hil_controller::limits`, which re-exports these
//! and says what each costs) checks them again on laws built without a scenario.

/// Largest output horizon Ny of UHPC, samples (`controller.ny`, `--ny`).
///
/// `hil design --law uhpc --ny 1000000 --lambda 1` takes 0.1 to 0.2 s and 52 MB on the
/// paper's model, 0.4 to 1.4 s and 52 MB on order-20 models ([`MAX_MODEL_ORDER`], d up to
/// [`MAX_DELAY`]).
pub const MAX_NY: usize = 1_000_000;

/// Largest output horizon Ny of GPC, samples (`controller.ny`, `--ny`).
///
/// The analysis evaluates the Ny preview gains on every frequency of its grid:
/// `hil design --law gpc --ny 20000 --nu 50 --lambda 1` takes 0.6 to 0.9 s and 24 MB on the
/// paper's model, 1.3 to 1.5 s and 45 MB on an order-20 model with d = 100.
pub const MAX_GPC_NY: usize = 20_000;

/// Largest Ny·Nu of GPC, entries of the step-response matrix G (`controller.nu`, `--nu`;
/// Nu defaults to Ny). G and its transpose take 16 MB at the limit, GᵀG at most
/// 8 MB (Nu <= 1000 since Nu <= Ny); `hil design --law gpc --ny 1000 --lambda 1`
/// (Nu = Ny = 1000, O(Ny·Nu²) = 10^9) takes 0.4 s and 31 MB.
pub const MAX_GPC_NY_NU: usize = 1_000_000;

/// Largest order of each model polynomial (`model.a`, `model.b`, `model.c`: coefficients
/// after the leading one; B's b_0 … b_nb count nb + 1), so at most `MAX_MODEL_ORDER + 1`
/// coefficients each.
pub const MAX_MODEL_ORDER: usize = 20;

/// Largest model delay d, samples (`model.d`; identification `--d`). GMV/MV have Ny = d,
/// and the degree of the closed loop, whose roots the analysis computes, grows with d.
pub const MAX_DELAY: usize = 100;
