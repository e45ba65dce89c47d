//! The plant crate's integration tests (its binary's arguments, the Modbus codec's
//! property tests), one test binary.

mod codec_props;
mod process_args;
