//! [`OpcuaLink`]: the map's nodes over an OPC UA session, one tick = one Write request (u and
//! the heartbeat) and one Read request (y with its status and timestamps), within
//! `timeout_ms`.
//!
//! The client runs on a tokio runtime of one worker thread owned by the link: the session's
//! event loop (keep-alives, the secure channel's renewal) and connects run there, so a
//! connect or a reconnect — a SignAndEncrypt handshake costs far more than a tick — happens
//! beside the ticks, never inside one. While the link is down or connecting an exchange
//! returns at once, its y a bad read. A lost connection (the event loop ended, a service
//! error) drops the session and the backoff governs the next attempt; a timed-out exchange
//! keeps the session (a late answer is matched by its request handle and dropped), but three
//! in a row drop it too.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::{Duration, Instant};

use hil_common::histogram::LatencyHistogram;
use hil_common::opcua_map::{NodeSpec, OpcuaSpec};
use opcua::types::{
    AttributeId, DataValue, DateTime, NodeId, ReadValueId, StatusCode, TimestampsToReturn, Variant,
    WriteValue,
};
use tokio::task::JoinHandle;

use super::codec::{NodeValue, node_id, numeric};
use super::session::{Connected, NodeMismatch, Opener, Security, check_nodes, status_text};
use crate::field::backoff::Backoff;
use crate::field::{Exchange, FieldError, FieldLink, LinkCounters, LinkError, LinkEvent, Reading};

/// Exchanges in a row without an answer after which the session is taken for lost.
pub const TIMEOUTS_TO_LOSS: u32 = 3;

/// Why a link could not be built or its first connect is refused for good.
#[derive(Debug, thiserror::Error)]
pub enum OpcuaError {
    /// A node id of the map does not parse.
    #[error(transparent)]
    NodeId(#[from] super::codec::BadNodeId),
    /// The security files or the password.
    #[error(transparent)]
    Security(#[from] super::session::SecurityError),
    /// The client's configuration was refused by the library.
    #[error("plant.opcua: the OPC UA client refuses its configuration: {0}")]
    Client(String),
    /// The I/O runtime or the PKI directory could not be made.
    #[error("cannot start the OPC UA client: {0}")]
    Runtime(#[from] std::io::Error),
    /// A node is not what the map says (it does not exist, or has another data type).
    #[error(transparent)]
    Node(#[from] NodeMismatch),
}

/// What the y reads carried: status codes, source timestamps, ages.
#[derive(Debug, Default)]
pub struct ReadLog {
    /// Reads per status code name (`Good`, `BadSensorFailure`).
    pub statuses: BTreeMap<String, u64>,
    /// Age of each value read (now − its source timestamp, or its server timestamp), ns.
    pub age: LatencyHistogram,
    /// Values older than `max_age_ms`.
    pub stale: u64,
    /// Values without any timestamp.
    pub without_timestamp: u64,
    /// The first and the last source timestamps seen (RFC 3339).
    pub first_source_timestamp: Option<String>,
    /// The last one.
    pub last_source_timestamp: Option<String>,
}

type Pending = JoinHandle<Result<Connected, String>>;

/// Why the first connect, before the run, did not succeed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FirstConnect {
    /// The server refused (a node not as the map says, an untrusted certificate, a refused
    /// identity, no such endpoint): the run must not start.
    #[error("{0}")]
    Refused(String),
    /// The server did not answer: the loop runs and the link retries with backoff.
    #[error("{0}")]
    Down(String),
}

/// The OPC UA connection of a field plant.
pub struct OpcuaLink {
    runtime: tokio::runtime::Runtime,
    spec: Arc<OpcuaSpec>,
    opener: Arc<Opener>,
    y: NodeId,
    u: NodeId,
    heartbeat: Option<NodeId>,
    timeout: Duration,
    max_age_ns: i64,
    conn: Option<Connected>,
    pending: Option<Pending>,
    backoff: Backoff,
    was_up: bool,
    timeouts_in_a_row: u32,
    last_failure: String,
    counters: LinkCounters,
    events: Vec<LinkEvent>,
    reads: ReadLog,
    _pki: tempfile::TempDir,
}

impl std::fmt::Debug for OpcuaLink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("OpcuaLink")
            .field("endpoint", &self.spec.endpoint)
            .field("connected", &self.conn.is_some())
            .field("counters", &self.counters)
            .finish()
    }
}

impl OpcuaLink {
    /// A link for a validated map sampled every `period_s` seconds (the default `max_age_ms`);
    /// nothing is connected yet. The security files and the password are read now.
    pub fn new(spec: &OpcuaSpec, period_s: f64) -> Result<Self, OpcuaError> {
        let security = Security::of(spec)?;
        let pki = tempfile::Builder::new().prefix("hil-opcua-pki").tempdir()?;
        let opener = Opener::new(spec, security, pki.path()).map_err(OpcuaError::Client)?;
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .thread_name("opcua-client")
            .enable_all()
            .build()?;
        let ms = |v: f64| Duration::from_secs_f64(v / 1e3);
        let max_age_ms = spec.max_age_ms.unwrap_or(period_s * 1e3);
        Ok(Self {
            runtime,
            y: node_id(&spec.y.node)?,
            u: node_id(&spec.u.node)?,
            heartbeat: spec
                .heartbeat
                .as_ref()
                .map(|h| node_id(&h.node))
                .transpose()?,
            timeout: ms(spec.timeout_ms),
            max_age_ns: (max_age_ms * 1e6) as i64,
            conn: None,
            pending: None,
            backoff: Backoff::new(ms(spec.backoff_initial_ms), ms(spec.backoff_max_ms)),
            was_up: false,
            timeouts_in_a_row: 0,
            last_failure: "never connected".into(),
            counters: LinkCounters::default(),
            events: Vec::new(),
            reads: ReadLog::default(),
            opener: Arc::new(opener),
            spec: Arc::new(spec.clone()),
            _pki: pki,
        })
    }

    /// The map.
    pub fn spec(&self) -> &OpcuaSpec {
        &self.spec
    }

    /// The security in use.
    pub fn security(&self) -> &Security {
        self.opener.security()
    }

    /// What the reads carried.
    pub fn reads(&self) -> &ReadLog {
        &self.reads
    }

    /// `max_age_ms` in effect.
    pub fn max_age_ms(&self) -> f64 {
        self.max_age_ns as f64 / 1e6
    }

    /// Connect now and check the nodes, waiting for it (before the run).
    pub fn connect_checked(&mut self) -> Result<(), FirstConnect> {
        if self.conn.is_some() {
            return Ok(());
        }
        let opener = self.opener.clone();
        let spec = self.spec.clone();
        let r = self.runtime.block_on(async move {
            let c = opener.open().await.map_err(|e| match e.refused {
                true => FirstConnect::Refused(e.reason),
                false => FirstConnect::Down(e.reason),
            })?;
            match check_nodes(&c.session, &spec).await {
                Ok(()) => Ok(c),
                Err(e) => {
                    let _ =
                        tokio::time::timeout(Duration::from_millis(500), c.session.disconnect())
                            .await;
                    Err(match e {
                        Ok(m) => FirstConnect::Refused(m.to_string()),
                        Err(why) => FirstConnect::Down(why),
                    })
                }
            }
        });
        // The caller reports this first attempt itself.
        let outcome = match r {
            Ok(c) => {
                self.up(c);
                Ok(())
            }
            Err(e) => {
                self.connect_failed(e.to_string());
                Err(e)
            }
        };
        self.events.clear();
        outcome
    }

    fn up(&mut self, c: Connected) {
        self.counters.connects += 1;
        if self.was_up {
            self.counters.reconnects += 1;
        }
        self.events.push(LinkEvent::Connected {
            reconnect: self.was_up,
        });
        self.was_up = true;
        self.timeouts_in_a_row = 0;
        self.backoff.succeeded();
        self.conn = Some(c);
    }

    fn connect_failed(&mut self, why: String) {
        let retry_in = self.backoff.failed(Instant::now());
        self.counters.failed_connects += 1;
        self.events.push(LinkEvent::ConnectFailed {
            error: why.clone(),
            retry_in,
        });
        self.last_failure = why;
    }

    fn lost(&mut self, why: String) {
        if let Some(c) = self.conn.take() {
            c.event_loop.abort();
            let s = c.session;
            // Close it on the worker, without waiting: the server may be gone.
            self.runtime.spawn(async move {
                let _ = tokio::time::timeout(Duration::from_millis(500), s.disconnect()).await;
            });
        }
        self.backoff.failed(Instant::now());
        self.counters.connection_losses += 1;
        self.events.push(LinkEvent::Lost(why.clone()));
        self.last_failure = why;
    }

    /// The session, if one is up; else start or collect a connect and say why not.
    fn ready(&mut self) -> Result<Arc<opcua::client::Session>, LinkError> {
        if let Some(c) = &self.conn
            && c.event_loop.is_finished()
        {
            let code = self
                .conn
                .as_mut()
                .map(|c| self.runtime.block_on(&mut c.event_loop))
                .and_then(Result::ok)
                .unwrap_or(StatusCode::BadConnectionClosed);
            self.lost(format!("connection lost: {}", status_text(code)));
        }
        if let Some(c) = &self.conn {
            return Ok(c.session.clone());
        }
        if let Some(p) = &self.pending {
            if !p.is_finished() {
                return Err(LinkError::Connecting {
                    last: self.last_failure.clone(),
                });
            }
            let p = self.pending.take().expect("checked");
            match self.runtime.block_on(p) {
                Ok(Ok(c)) => {
                    self.up(c);
                    return Ok(self.conn.as_ref().expect("just set").session.clone());
                }
                Ok(Err(why)) => self.connect_failed(why),
                Err(join) => self.connect_failed(format!("the connect task failed: {join}")),
            }
        }
        if let Err(left) = self.backoff.ready(Instant::now()) {
            return Err(LinkError::Backoff {
                retry_in_ms: left.as_secs_f64() * 1e3,
                last: self.last_failure.clone(),
            });
        }
        let opener = self.opener.clone();
        let spec = self.spec.clone();
        self.pending = Some(self.runtime.spawn(async move {
            let c = opener.open().await.map_err(|e| e.reason)?;
            match check_nodes(&c.session, &spec).await {
                Ok(()) => Ok(c),
                Err(e) => {
                    let _ =
                        tokio::time::timeout(Duration::from_millis(500), c.session.disconnect())
                            .await;
                    Err(match e {
                        Ok(m) => m.to_string(),
                        Err(why) => why,
                    })
                }
            }
        }));
        Err(LinkError::Connecting {
            last: self.last_failure.clone(),
        })
    }

    fn write_value(node: &NodeId, v: Variant) -> WriteValue {
        WriteValue {
            node_id: node.clone(),
            attribute_id: AttributeId::Value as u32,
            index_range: Default::default(),
            value: DataValue::value_only(v),
        }
    }

    /// Run `writes` then (when `read`) the read of y, within the timeout.
    fn run(
        &mut self,
        writes: Vec<WriteValue>,
        read: bool,
    ) -> Result<(Vec<StatusCode>, Option<DataValue>), LinkError> {
        let session = self.ready()?;
        let y = self.y.clone();
        let timeout = self.timeout;
        let work = async move {
            let w = session.write(&writes).await?;
            if !read {
                return Ok((w, None));
            }
            let r = session
                .read(&[ReadValueId::from(&y)], TimestampsToReturn::Both, 0.0)
                .await?;
            Ok::<_, opcua::types::Error>((w, r.into_iter().next()))
        };
        match self
            .runtime
            .block_on(async move { tokio::time::timeout(timeout, work).await })
        {
            Ok(Ok(x)) => {
                self.timeouts_in_a_row = 0;
                Ok(x)
            }
            Ok(Err(e)) => {
                let why = format!("service call failed: {}", status_text(e.status()));
                self.lost(why.clone());
                Err(LinkError::Transport(why))
            }
            Err(_) => {
                self.counters.timeouts += 1;
                self.timeouts_in_a_row += 1;
                if self.timeouts_in_a_row >= TIMEOUTS_TO_LOSS {
                    self.lost(format!(
                        "{TIMEOUTS_TO_LOSS} exchanges in a row without an answer within {} ms",
                        timeout.as_millis()
                    ));
                }
                Err(LinkError::Timeout {
                    timeout_ms: timeout.as_secs_f64() * 1e3,
                })
            }
        }
    }

    fn write_status(node: &NodeId, s: Option<&StatusCode>) -> Result<(), FieldError> {
        match s {
            Some(s) if s.is_good() => Ok(()),
            Some(s) => Err(FieldError::Refused(format!(
                "the server refused the write to {node}: {}",
                status_text(*s)
            ))),
            None => Err(FieldError::Malformed(format!(
                "the server answered no status for the write to {node}"
            ))),
        }
    }

    /// y from its data value: the status and the age decide whether it can be used.
    fn reading(&mut self, dv: Option<DataValue>) -> Result<Reading, FieldError> {
        let Some(dv) = dv else {
            return Err(FieldError::Malformed(format!(
                "the server answered no value for {}",
                self.y
            )));
        };
        let status = dv.status();
        *self.reads.statuses.entry(status.to_string()).or_default() += 1;
        let y_spec: &NodeSpec = &self.spec.y;
        let value = dv.value.as_ref().and_then(numeric);
        let ts = dv.source_timestamp.or(dv.server_timestamp);
        if let Some(src) = dv.source_timestamp {
            let text = src.to_rfc3339();
            self.reads
                .first_source_timestamp
                .get_or_insert_with(|| text.clone());
            self.reads.last_source_timestamp = Some(text);
        }
        let age_ns = ts.map(|t| (DateTime::now().ticks() - t.ticks()).saturating_mul(100));
        match age_ns {
            Some(a) => self.reads.age.record_signed(a.max(0)),
            None => self.reads.without_timestamp += 1,
        }
        if !status.is_good() {
            return Ok(Reading {
                y: value.map_or(f64::NAN, |v| y_spec.to_engineering(v)),
                doubt: Some(format!("{}: status {}", self.y, status_text(status))),
            });
        }
        let Some(v) = value else {
            return Err(FieldError::Malformed(format!(
                "{}: the value is {:?}, not a number",
                self.y,
                dv.value.as_ref().map(Variant::type_id)
            )));
        };
        let y = y_spec.to_engineering(v);
        if let Some(a) = age_ns
            && a > self.max_age_ns
        {
            self.reads.stale += 1;
            return Ok(Reading {
                y,
                doubt: Some(format!(
                    "{}: the value is {:.1} ms old, older than max_age_ms = {}",
                    self.y,
                    a as f64 / 1e6,
                    self.max_age_ms()
                )),
            });
        }
        Ok(Reading { y, doubt: None })
    }
}

impl FieldLink for OpcuaLink {
    type Command = NodeValue;

    fn protocol(&self) -> &'static str {
        "opcua"
    }

    fn endpoint(&self) -> &str {
        &self.spec.endpoint
    }

    fn has_heartbeat(&self) -> bool {
        self.heartbeat.is_some()
    }

    fn connect(&mut self) -> Result<(), String> {
        self.connect_checked().map_err(|e| e.to_string())
    }

    fn exchange(&mut self, u: &NodeValue, heartbeat: u16) -> Exchange {
        let mut writes = vec![Self::write_value(&self.u, Variant::from(*u))];
        if let Some(h) = &self.heartbeat {
            writes.push(Self::write_value(h, Variant::UInt16(heartbeat)));
        }
        match self.run(writes, true) {
            Ok((statuses, dv)) => {
                let write_u = Self::write_status(&self.u, statuses.first());
                let heartbeat = match &self.heartbeat {
                    Some(h) => Self::write_status(h, statuses.get(1)),
                    None => Ok(()),
                };
                let read_y = self.reading(dv);
                Exchange {
                    write_u,
                    read_y,
                    heartbeat,
                }
            }
            Err(e) => Exchange::failed(&FieldError::Link(e)),
        }
    }

    fn write_u(&mut self, u: &NodeValue) -> Result<(), FieldError> {
        let writes = vec![Self::write_value(&self.u, Variant::from(*u))];
        let (statuses, _) = self.run(writes, false)?;
        Self::write_status(&self.u, statuses.first())
    }

    fn take_events(&mut self) -> Vec<LinkEvent> {
        std::mem::take(&mut self.events)
    }

    fn counters(&self) -> LinkCounters {
        self.counters
    }
}

impl Drop for OpcuaLink {
    fn drop(&mut self) {
        if let Some(p) = self.pending.take() {
            p.abort();
        }
        if let Some(c) = self.conn.take() {
            let s = c.session;
            let _ = self.runtime.block_on(async move {
                tokio::time::timeout(Duration::from_millis(500), s.disconnect()).await
            });
            c.event_loop.abort();
        }
    }
}
