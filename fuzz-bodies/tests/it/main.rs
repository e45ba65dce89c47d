//! The fuzz bodies on stable (kept inputs, property tests of received samples), one test
//! binary.

mod received_props;
mod regressions;
