//! The monitor crate's integration tests (its binary's arguments, `samples.bin`'s
//! property tests), one test binary.

mod process_args;
mod record_props;
