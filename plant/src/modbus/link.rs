//! The connection to the device: tokio-modbus's TCP client on a current-thread tokio
//! runtime owned by the link, one time budget per batch of requests, reconnects with
//! backoff.
//!
//! [`Link::run`] executes a batch of [`Op`]s in order within one deadline (connect included
//! when the link is down and the backoff allows an attempt), so a tick never waits longer
//! than the timeout whatever the device does. A transport error or a timeout drops the
//! connection (a late answer would otherwise be taken for the next request's) and starts
//! the backoff; a Modbus exception is the device's answer to one request and keeps it.

use std::time::{Duration, Instant};

use hil_common::modbus_map::RegisterKind;
use tokio_modbus::client::{Context, Reader, Writer};
use tokio_modbus::{ExceptionCode, Slave};

use crate::field::backoff::Backoff;
pub use crate::field::link::{LinkCounters, LinkError, LinkEvent};

/// One request of a batch.
#[derive(Debug, Clone, PartialEq)]
pub enum Op {
    /// Read `count` registers from `address` of an input or holding table.
    Read {
        /// `Input` (function 4) or `Holding` (function 3).
        kind: RegisterKind,
        /// First register.
        address: u16,
        /// Registers to read.
        count: u16,
    },
    /// Write holding registers from `address`: one word with function 6, more with 16.
    Write {
        /// First register.
        address: u16,
        /// The words, lowest address first.
        words: Vec<u16>,
    },
}

/// Why an operation did not complete.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OpError {
    /// The device answered with a Modbus exception (the connection stays up).
    #[error("device exception: {0}")]
    Exception(String),
    /// The request cannot be expressed for this table (validation refuses such maps).
    #[error("unsupported request: {0}")]
    Unsupported(String),
    /// There was no usable connection for it.
    #[error(transparent)]
    Link(#[from] LinkError),
}

/// The device connection.
pub struct Link {
    runtime: tokio::runtime::Runtime,
    addr: String,
    unit: Slave,
    timeout: Duration,
    ctx: Option<Context>,
    backoff: Backoff,
    was_up: bool,
    last_failure: String,
    counters: LinkCounters,
    events: Vec<LinkEvent>,
}

impl std::fmt::Debug for Link {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Link")
            .field("addr", &self.addr)
            .field("unit", &self.unit)
            .field("timeout", &self.timeout)
            .field("connected", &self.ctx.is_some())
            .field("counters", &self.counters)
            .finish()
    }
}

impl Link {
    /// A link to `host:port`, unit `unit_id`, with a budget of `timeout` per batch and the
    /// given backoff. Nothing is connected yet.
    pub fn new(
        host: &str,
        port: u16,
        unit_id: u8,
        timeout: Duration,
        backoff: Backoff,
    ) -> std::io::Result<Self> {
        let runtime = tokio::runtime::Builder::new_current_thread()
            .enable_io()
            .enable_time()
            .build()?;
        let addr = if host.contains(':') && !host.starts_with('[') {
            format!("[{host}]:{port}")
        } else {
            format!("{host}:{port}")
        };
        Ok(Self {
            runtime,
            addr,
            unit: Slave(unit_id),
            timeout,
            ctx: None,
            backoff,
            was_up: false,
            last_failure: "never connected".into(),
            counters: LinkCounters::default(),
            events: Vec::new(),
        })
    }

    /// `host:port`.
    pub fn addr(&self) -> &str {
        &self.addr
    }

    /// Whether a connection is up.
    pub fn is_connected(&self) -> bool {
        self.ctx.is_some()
    }

    /// The connection counters so far.
    pub fn counters(&self) -> LinkCounters {
        self.counters
    }

    /// Connection events since the last call.
    pub fn take_events(&mut self) -> Vec<LinkEvent> {
        std::mem::take(&mut self.events)
    }

    /// Connect now if the link is down and the backoff allows it (within the time budget).
    /// `Err` is the reason the link is down.
    pub fn connect(&mut self) -> Result<(), String> {
        self.run(&[]);
        match self.ctx {
            Some(_) => Ok(()),
            None => Err(self.last_failure.clone()),
        }
    }

    /// Run `ops` in order within one time budget. Returns one result per op: the registers
    /// read (empty for a write), or why it did not complete. After a link failure the rest
    /// of the batch is not attempted and carries the same error.
    pub fn run(&mut self, ops: &[Op]) -> Vec<Result<Vec<u16>, OpError>> {
        let mut results: Vec<Result<Vec<u16>, OpError>> = Vec::with_capacity(ops.len());
        let start = Instant::now();
        if self.ctx.is_none()
            && let Err(left) = self.backoff.ready(start)
        {
            let e = LinkError::Backoff {
                retry_in_ms: left.as_secs_f64() * 1e3,
                last: self.last_failure.clone(),
            };
            return ops.iter().map(|_| Err(e.clone().into())).collect();
        }
        let timeout = self.timeout;
        let addr = self.addr.clone();
        let unit = self.unit;
        let mut connected_now = false;
        let mut link_error: Option<LinkError> = None;
        let timed_out = {
            let ctx = &mut self.ctx;
            let results = &mut results;
            let link_error = &mut link_error;
            let connected_now = &mut connected_now;
            let batch = async move {
                if ctx.is_none() {
                    match connect(&addr, unit).await {
                        Ok(c) => {
                            *ctx = Some(c);
                            *connected_now = true;
                        }
                        Err(e) => {
                            *link_error = Some(e);
                            return;
                        }
                    }
                }
                let Some(c) = ctx.as_mut() else { return };
                for op in ops {
                    match execute(c, op).await {
                        Ok(words) => results.push(Ok(words)),
                        Err(OpError::Link(e)) => {
                            *link_error = Some(e);
                            return;
                        }
                        Err(e) => results.push(Err(e)),
                    }
                }
            };
            // The timer must be created inside the runtime.
            self.runtime
                .block_on(async move { tokio::time::timeout(timeout, batch).await })
                .is_err()
        };
        let now = Instant::now();
        if connected_now {
            self.counters.connects += 1;
            if self.was_up {
                self.counters.reconnects += 1;
            }
            self.events.push(LinkEvent::Connected {
                reconnect: self.was_up,
            });
            self.was_up = true;
            self.backoff.succeeded();
        }
        if timed_out {
            self.counters.timeouts += 1;
            link_error = Some(LinkError::Timeout {
                timeout_ms: timeout.as_secs_f64() * 1e3,
            });
        }
        if let Some(e) = &link_error {
            self.last_failure = e.to_string();
            let retry_in = self.backoff.failed(now);
            match self.ctx.take() {
                // Up (or just connected) and broken during the batch.
                Some(_) => {
                    self.counters.connection_losses += 1;
                    self.events.push(LinkEvent::Lost(e.to_string()));
                }
                None => {
                    self.counters.failed_connects += 1;
                    self.events.push(LinkEvent::ConnectFailed {
                        error: e.to_string(),
                        retry_in,
                    });
                }
            }
            while results.len() < ops.len() {
                results.push(Err(e.clone().into()));
            }
        }
        results
    }
}

/// Resolve and connect within the caller's budget (no Nagle delay: one request in flight).
async fn connect(addr: &str, unit: Slave) -> Result<Context, LinkError> {
    let fail = |reason: String| LinkError::Connect {
        addr: addr.to_string(),
        reason,
    };
    let mut last = String::from("the name resolved to no address");
    for sa in tokio::net::lookup_host(addr)
        .await
        .map_err(|e| fail(e.to_string()))?
    {
        match tokio::net::TcpStream::connect(sa).await {
            Ok(stream) => {
                stream.set_nodelay(true).map_err(|e| fail(e.to_string()))?;
                return Ok(tokio_modbus::client::tcp::attach_slave(stream, unit));
            }
            Err(e) => last = e.to_string(),
        }
    }
    Err(fail(last))
}

async fn execute(c: &mut Context, op: &Op) -> Result<Vec<u16>, OpError> {
    let answer = match op {
        Op::Read {
            kind: RegisterKind::Input,
            address,
            count,
        } => c.read_input_registers(*address, *count).await,
        Op::Read {
            kind: RegisterKind::Holding,
            address,
            count,
        } => c.read_holding_registers(*address, *count).await,
        Op::Read { kind, .. } => {
            return Err(OpError::Unsupported(format!(
                "read of the {} table",
                kind.as_str()
            )));
        }
        Op::Write { address, words } if words.len() == 1 => c
            .write_single_register(*address, words[0])
            .await
            .map(|r| r.map(|()| Vec::new())),
        Op::Write { address, words } => c
            .write_multiple_registers(*address, words)
            .await
            .map(|r| r.map(|()| Vec::new())),
    };
    match answer {
        Ok(Ok(words)) => Ok(words),
        Ok(Err(code)) => Err(OpError::Exception(exception_text(code))),
        Err(e) => Err(LinkError::Transport(e.to_string()).into()),
    }
}

fn exception_text(code: ExceptionCode) -> String {
    format!("{code} (code 0x{:02X})", u8::from(code))
}
