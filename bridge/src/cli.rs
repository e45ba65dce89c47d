//! The command line of `hil-bridge` (also `hil bridge`, which runs it).

use std::path::PathBuf;

use clap::Parser;
use hil_common::launchfile::BridgeWake;

use crate::options::{BridgeOptions, DEFAULT_PEER_TIMEOUT_S, DEFAULT_QUEUE, OptionsError, Tls};

/// Link this host's part of a stack to the other hosts' parts over Zenoh.
#[derive(Debug, Parser)]
#[command(name = "hil-bridge", version)]
pub struct Args {
    /// The stack (without the host).
    #[arg(long)]
    pub stack: String,
    /// This host's name, as in the launch file's [hosts] table; the local part of the
    /// stack lives in iceoryx2 domain <stack>@<host>.
    #[arg(long)]
    pub host: String,
    /// The processes on this host, comma-separated (monitor, controller, plant); the
    /// others run elsewhere.
    #[arg(long, value_delimiter = ',', required = true)]
    pub here: Vec<String>,
    /// The other hosts whose bridges must be up before this one is ready
    /// (comma-separated; default: any one).
    #[arg(long, value_delimiter = ',')]
    pub expect: Vec<String>,
    /// Zenoh endpoint to listen on, e.g. tcp/0.0.0.0:7447 or tls/0.0.0.0:7447 (repeatable).
    #[arg(long)]
    pub listen: Vec<String>,
    /// Zenoh endpoint of a peer bridge, e.g. tcp/198.18.0.1:7447 (repeatable).
    #[arg(long)]
    pub connect: Vec<String>,
    /// A Zenoh configuration file (JSON5) to start from.
    #[arg(long)]
    pub zenoh_config: Option<PathBuf>,
    /// PEM certificate authority for tls/ endpoints.
    #[arg(long)]
    pub tls_root_ca: Option<PathBuf>,
    /// PEM certificate of this bridge (with --tls-key: mutual TLS).
    #[arg(long)]
    pub tls_cert: Option<PathBuf>,
    /// PEM private key of this bridge.
    #[arg(long)]
    pub tls_key: Option<PathBuf>,
    /// Directory where bridge.json is written at the end.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Seconds to wait for the peer bridges before giving up (0 < s <= 3600; the default is
    /// the launch file's `peer_timeout_s` default).
    #[arg(long, default_value_t = DEFAULT_PEER_TIMEOUT_S)]
    pub peer_timeout_s: f64,
    /// The bridge's subscriber queue on the sensor and command services it sends, samples
    /// (4096..=65536); while the link is slower than the loop, the oldest sample is dropped
    /// and counted.
    #[arg(long, default_value_t = DEFAULT_QUEUE)]
    pub queue: usize,
    /// How the bridge waits for the samples this host's processes publish: event (sleep
    /// until the publisher's notification) or busy (spin on the queues: a core kept busy,
    /// no wake-up on the way out).
    #[arg(long, value_enum, default_value_t = BridgeWake::Event)]
    pub wake: BridgeWake,
}

impl Args {
    /// The checked options.
    pub fn options(&self) -> Result<BridgeOptions, OptionsError> {
        BridgeOptions::new(
            &self.stack,
            &self.host,
            &self.here,
            &self.expect,
            self.listen.clone(),
            self.connect.clone(),
            self.zenoh_config.clone(),
            Tls {
                root_ca: self.tls_root_ca.clone(),
                cert: self.tls_cert.clone(),
                key: self.tls_key.clone(),
            },
            self.out.clone(),
            self.peer_timeout_s,
            self.queue,
        )
        .map(|o| BridgeOptions {
            wake: self.wake,
            ..o
        })
    }
}
