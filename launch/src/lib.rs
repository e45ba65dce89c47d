//! Library side of the `hil` command: the offline simulator shared by `hil simulate` and the
//! end-to-end tests.

pub mod identify;
pub mod sim;
