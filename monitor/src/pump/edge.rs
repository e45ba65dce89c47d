//! The pump's one edge, as a trait: whatever delivers the stack's samples. The process
//! implements it over iceoryx2 ([`crate::source::StackSource`], wrapped in
//! [`crate::metrics::Metered`]); the unit tests over a scripted fake on a manual clock.

use crate::record::Record;
use std::time::Duration;

/// Where the samples come from.
pub trait SampleSource {
    /// Why the source failed.
    type Error: std::fmt::Display;

    /// Sleep until samples may be available, at most `timeout`.
    fn wait(&mut self, timeout: Duration) -> Result<(), Self::Error>;

    /// Append every sample received so far to `out`, each with its receive time.
    fn drain(&mut self, out: &mut Vec<Record>) -> Result<(), Self::Error>;

    /// Whether the processes that publish the loop's samples are there: `Some(false)` once
    /// they are all gone, `None` when the source cannot tell (the default, for scripted
    /// sources). Asked at most once per [`super::PumpConfig::loop_look`].
    fn loop_present(&mut self) -> Option<bool> {
        None
    }
}
