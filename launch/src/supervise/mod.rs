//! The process plumbing of `hil run`: child processes, the run directory, the start /
//! supervise / stop sequence of one stack (its decisions in [`machine`], on an injected
//! clock), and the run's outcome read back from its report.

pub mod argv;
pub mod child;
pub mod child_log;
pub mod hosts;
pub mod live_stack;
pub mod machine;
pub mod outcome;
pub mod run_dir;
pub mod stack;
