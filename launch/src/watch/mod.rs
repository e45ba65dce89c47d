//! Watching running stacks from outside: `hil ls` and `hil top`.
//!
//! - [`discover`]: the stacks of this host from iceoryx2 discovery (domains, nodes,
//!   services) and the plant's command line (scenario, time mode);
//! - [`live`]: the read-only subscriptions ([`live::LiveSource`]) behind the
//!   [`live::WatchSource`] and [`live::SetpointSink`] traits;
//! - [`state`]: the view of one stack fed with samples ([`state::StackView`]) and what it
//!   shows ([`state::Snapshot`]), pure;
//! - [`window`]: sliding-window latency percentiles;
//! - [`procfs`]: CPU and memory of a process from `/proc`;
//! - [`app`]: the keys and modes of `hil top`;
//! - [`render`]: the ratatui drawing of a snapshot;
//! - [`progress`]: the live progress line of `hil run` and `hil soak` on a terminal.

pub mod app;
pub mod discover;
pub mod live;
pub mod procfs;
pub mod progress;
pub mod render;
pub mod state;
pub mod window;
