//! The `hil` binary's integration tests, one test binary.

mod bench_jitter;
mod cli;
mod ident_cstr;
mod top_view;
