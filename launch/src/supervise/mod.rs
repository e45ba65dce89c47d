//! The process plumbing of `hil run`: child processes, the run directory, and the start /
//! supervise / stop sequence of one stack.

pub mod child;
pub mod child_log;
pub mod hosts;
pub mod run_dir;
pub mod stack;
