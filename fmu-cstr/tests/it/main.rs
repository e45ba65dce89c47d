//! The CSTR FMU's integration tests (bit identity with the emulator, fmpy's checks), one
//! test binary.

// Helpers the modules share.
mod support;

mod bit_identity;
mod fmpy;
