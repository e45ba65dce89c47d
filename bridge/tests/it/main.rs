//! The bridge's integration tests (TLS, untrusted peers), one test binary.

// Helpers the modules share.
mod common;

mod tls;
mod untrusted;
