//! Library side of the `hil` command, shared with the end-to-end tests:
//!
//! - [`offline_sim`]: the offline simulator behind `hil simulate`;
//! - [`ident_experiment`]: the identification experiments and fit behind `hil identify`;
//! - [`open_loop`]: a controller regression-tested against recorded plant data (`hil replay
//!   --controller-under-test`);
//! - [`paper`]: the tables and figures of `hil paper`;
//! - [`watch`]: the stacks of this host and the live view behind `hil ls` and `hil top`.

pub mod ident_experiment;
pub mod offline_sim;
pub mod open_loop;
pub mod paper;
pub mod watch;
