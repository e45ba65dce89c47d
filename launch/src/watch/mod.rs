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
//! - [`text`]: a snapshot as plain text (`hil top --once`);
//! - [`progress`]: the live progress line of `hil run`, `hil soak`, `hil identify --live`
//!   and `hil bench watch` on a terminal;
//! - [`pty`]: a child process on a pseudo-terminal of its own (`hil top` in the bench);
//! - [`overhead`]: `hil bench watch`, the loop's latency with and without watchers.

pub mod app;
pub mod discover;
pub mod live;
pub mod overhead;
pub mod procfs;
pub mod progress;
pub mod pty;
pub mod render;
pub mod state;
pub mod text;
pub mod window;
