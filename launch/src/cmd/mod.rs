//! The verbs of `hil`, one module each with its own `Args` and `main`:
//!
//! - [`design`]: design a law, print R, S, T and its robustness;
//! - [`simulate`]: run a scenario offline (`hil_launch::offline_sim` does the work);
//! - [`run`]: start, supervise and stop a stack (`crate::supervise` holds the plumbing);
//! - [`bridge`]: run `hil-bridge`, the gateway of a stack split across hosts;
//! - [`setpoint`]: change the setpoint of a running stack;
//! - [`ls`]: the stacks running on this host;
//! - [`top`]: a live view of one running stack (`hil_launch::watch` does the work);
//! - [`soak`]: a long run with every process's memory and descriptors sampled;
//! - [`identify`]: from an experiment or recorded data to a model file
//!   (`hil_launch::ident_experiment` runs the experiments and the fit);
//! - [`fmu`]: inspect, check and pack FMUs;
//! - [`probe`]: read a Modbus device's or an OPC UA server's mapped signals once, browse a server;
//! - [`export`]: a run's record as an MCAP file;
//! - [`replay`]: a record published again onto a stack;
//! - [`paper`]: the paper's tables and figures, regenerated (`hil_launch::paper`);
//! - [`bench`]: the benchmarks of the `hil-bench` crate and `hil bench watch`.

pub mod bench;
pub mod bridge;
pub mod design;
pub mod export;
pub mod fmu;
pub mod identify;
pub mod ls;
pub mod paper;
pub mod probe;
pub mod replay;
pub mod run;
pub mod setpoint;
pub mod simulate;
pub mod soak;
pub mod top;
