//! The node map of an OPC UA plant: the server's endpoint, the nodes of the measured output
//! `y`, the actuator command `u` and the heartbeat, how values convert to engineering units,
//! the actuator limits, the link timing, security and identity.
//!
//! Plain serde data and its validation; the client that uses it is `hil_plant::opcua`. It
//! sits in a scenario's `[plant.opcua]` table (with `[plant] kind = "opcua"`), or at the top
//! level of a map file of its own (for `hil probe`):
//!
//! ```toml
//! endpoint = "opc.tcp://192.0.2.10:4840/plc"   # the server's endpoint URL
//! timeout_ms = 50             # optional, default 50: one tick's exchange (write u, read y, heartbeat), ms
//! connect_timeout_ms = 5000   # optional, default 5000: one connect (outside the tick), ms
//! backoff_initial_ms = 100    # optional, default 100: first wait before a reconnect, ms (doubles each failure)
//! backoff_max_ms = 5000       # optional, default 5000: longest wait between reconnects, ms
//! max_age_ms = 300            # optional, default one period: an older y (source timestamp) is a bad read
//! u_min = -2.0                # the actuator never receives less (engineering units of u)
//! u_max = 8.0                 # ... nor more
//! application_uri = "urn:hil:plant"   # optional, default urn:hil:plant: the client certificate's URI
//!
//! [y]                         # measured output (reactor temperature)
//! node = "ns=2;s=Reactor.Temperature"   # numeric (ns=2;i=1001), string, GUID or opaque ids
//! scale = 1.0                 # engineering = value · scale + offset; default 1
//! offset = 0.0                # default 0
//!
//! [u]                         # actuator command (cooling jacket)
//! node = "ns=2;s=Reactor.Cooling"
//! type = "double"             # double | float | int16: the node's data type (checked before the run)
//! scale = 1.0
//!
//! [heartbeat]                 # optional: a UInt16 node, +1 (wrapping) every tick
//! node = "ns=2;s=Reactor.Heartbeat"
//!
//! [security]                  # optional, default policy = "none"
//! policy = "basic256sha256"   # none | basic256sha256
//! mode = "sign_and_encrypt"   # sign | sign_and_encrypt (none with policy none)
//! certificate = "pki/client.der"        # the client's certificate (DER or PEM), relative to the scenario
//! private_key = "pki/client_key.pem"    # its private key (PEM)
//! trusted_server_certs = "pki/trusted"  # a directory of the server certificates to trust, or:
//! # server_thumbprint = "8e96…"         # the SHA-1 thumbprint of the one to trust (hex)
//!
//! [user]                      # optional, default anonymous
//! name = "operator"
//! password_file = "secrets/opcua-password"   # or password_env = "HIL_OPCUA_PASSWORD"; never the password itself
//! ```
//!
//! Every error names the file, the field (`plant.opcua.u.type`) and the value.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::config::error::{ConfigError, Table};

/// Default `timeout_ms`: one tick's exchange, ms.
pub const DEFAULT_TIMEOUT_MS: f64 = 50.0;
/// Default `connect_timeout_ms`: one connect or reconnect, ms.
pub const DEFAULT_CONNECT_TIMEOUT_MS: f64 = 5000.0;
/// Default `backoff_initial_ms`, ms.
pub const DEFAULT_BACKOFF_INITIAL_MS: f64 = 100.0;
/// Default `backoff_max_ms`, ms.
pub const DEFAULT_BACKOFF_MAX_MS: f64 = 5000.0;
/// Longest time any of the link's times may be, ms (one day).
pub const MAX_LINK_MS: f64 = 86_400_000.0;
/// Default `application_uri`.
pub const DEFAULT_APPLICATION_URI: &str = "urn:hil:plant";
/// Longest node id, characters.
pub const MAX_NODE_ID_CHARS: usize = 4096;

/// The data type of the node u is written to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NodeType {
    /// OPC UA Double (i=11).
    Double,
    /// OPC UA Float (i=10).
    Float,
    /// OPC UA Int16 (i=4), with scale and offset to engineering units.
    Int16,
}

impl NodeType {
    /// The OPC UA name (`Double`, `Float`, `Int16`).
    pub fn as_str(self) -> &'static str {
        match self {
            NodeType::Double => "Double",
            NodeType::Float => "Float",
            NodeType::Int16 => "Int16",
        }
    }
}

/// A value on one node and its conversion: engineering = value · `scale` + `offset`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NodeSpec {
    /// The node id in its string form (`ns=2;s=Reactor.Temperature`, `ns=2;i=1001`).
    pub node: String,
    /// The data type (u only: `double`, `float` or `int16`; y accepts any numeric type).
    #[serde(default, rename = "type")]
    pub data_type: Option<NodeType>,
    /// Engineering units per unit of the node's value; default 1.
    #[serde(default = "one")]
    pub scale: f64,
    /// Engineering value of a node value of 0; default 0.
    #[serde(default)]
    pub offset: f64,
}

impl NodeSpec {
    /// Engineering value of a node value.
    pub fn to_engineering(&self, raw: f64) -> f64 {
        raw * self.scale + self.offset
    }

    /// Node value of an engineering value (the inverse of [`Self::to_engineering`]).
    pub fn to_raw(&self, engineering: f64) -> f64 {
        (engineering - self.offset) / self.scale
    }
}

/// The heartbeat: a UInt16 node the plant increments (wrapping) every tick.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HeartbeatNode {
    /// The node id.
    pub node: String,
}

/// The security policy of the secure channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Policy {
    /// No security (messages in clear, anonymous or user name in clear).
    #[default]
    None,
    /// Basic256Sha256: RSA 2048+ certificates, AES-256, SHA-256.
    Basic256sha256,
}

/// The message security mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// No security (with policy `none` only).
    None,
    /// Messages signed.
    Sign,
    /// Messages signed and encrypted.
    SignAndEncrypt,
}

/// Security of the connection.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SecuritySpec {
    /// The policy; default `none`.
    #[serde(default)]
    pub policy: Policy,
    /// The mode; default `none` with policy `none`, `sign_and_encrypt` with another.
    #[serde(default)]
    pub mode: Option<Mode>,
    /// The client's certificate, DER or PEM (by extension); relative to the scenario file.
    #[serde(default)]
    pub certificate: Option<PathBuf>,
    /// The client's private key, PEM; relative to the scenario file.
    #[serde(default)]
    pub private_key: Option<PathBuf>,
    /// A directory of server certificates (DER or PEM) to trust; relative to the scenario.
    #[serde(default)]
    pub trusted_server_certs: Option<PathBuf>,
    /// The SHA-1 thumbprint (40 hex digits, colons allowed) of the one server certificate to
    /// trust.
    #[serde(default)]
    pub server_thumbprint: Option<String>,
}

impl SecuritySpec {
    /// The mode in effect.
    pub fn effective_mode(&self) -> Mode {
        match (self.policy, self.mode) {
            (_, Some(m)) => m,
            (Policy::None, None) => Mode::None,
            (_, None) => Mode::SignAndEncrypt,
        }
    }
}

/// A user name identity; the password comes from a file or the environment, never from
/// the scenario (whose text is copied into the run's report).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UserSpec {
    /// The user name.
    pub name: String,
    /// A file whose first line is the password; relative to the scenario file.
    #[serde(default)]
    pub password_file: Option<PathBuf>,
    /// An environment variable that holds the password.
    #[serde(default)]
    pub password_env: Option<String>,
}

/// An OPC UA plant: endpoint, nodes, actuator limits, link timing, security and identity.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OpcuaSpec {
    /// The endpoint URL, `opc.tcp://host:port[/path]`.
    pub endpoint: String,
    /// Longest time one tick may spend on the server (write u, read y, heartbeat), ms;
    /// default 50 ms ([`DEFAULT_TIMEOUT_MS`]).
    #[serde(default = "default_timeout_ms")]
    pub timeout_ms: f64,
    /// Longest time one connect may take (endpoints, secure channel, session), ms; default
    /// 5000 ms. Connects happen outside the tick's exchange.
    #[serde(default = "default_connect_timeout_ms")]
    pub connect_timeout_ms: f64,
    /// Wait before the first reconnect after a failure, ms; doubles per failure.
    #[serde(default = "default_backoff_initial_ms")]
    pub backoff_initial_ms: f64,
    /// Longest wait between two reconnect attempts, ms.
    #[serde(default = "default_backoff_max_ms")]
    pub backoff_max_ms: f64,
    /// A y whose source timestamp is older than this is a bad read, ms; default one
    /// sampling period.
    #[serde(default)]
    pub max_age_ms: Option<f64>,
    /// Lowest command the actuator may receive, engineering units of u.
    pub u_min: f64,
    /// Highest command the actuator may receive, engineering units of u.
    pub u_max: f64,
    /// The client's application URI (it must match the client certificate's).
    #[serde(default = "default_application_uri")]
    pub application_uri: String,
    /// The measured output.
    pub y: NodeSpec,
    /// The actuator command (its `type` is required).
    pub u: NodeSpec,
    /// The heartbeat node; optional.
    #[serde(default)]
    pub heartbeat: Option<HeartbeatNode>,
    /// Security; default none.
    #[serde(default)]
    pub security: SecuritySpec,
    /// The user; default anonymous.
    #[serde(default)]
    pub user: Option<UserSpec>,
}

fn one() -> f64 {
    1.0
}
fn default_timeout_ms() -> f64 {
    DEFAULT_TIMEOUT_MS
}
fn default_connect_timeout_ms() -> f64 {
    DEFAULT_CONNECT_TIMEOUT_MS
}
fn default_backoff_initial_ms() -> f64 {
    DEFAULT_BACKOFF_INITIAL_MS
}
fn default_backoff_max_ms() -> f64 {
    DEFAULT_BACKOFF_MAX_MS
}
fn default_application_uri() -> String {
    DEFAULT_APPLICATION_URI.to_string()
}

impl OpcuaSpec {
    /// Parse and validate a map file whose keys are at the top level; `origin` names the
    /// file in errors, and relative files are taken relative to the file's directory.
    pub fn from_file(path: &Path) -> Result<Self, ConfigError> {
        let origin = path.display().to_string();
        let text = crate::config::read::read_config(path, &origin)?;
        let mut spec = Self::from_toml_str(&text, &origin)?;
        spec.resolve(path.parent().unwrap_or_else(|| Path::new("")));
        Ok(spec)
    }

    /// Parse and validate a map whose keys are at the top level.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let spec: OpcuaSpec = crate::config::error::from_toml(text, origin)?;
        spec.validate(origin, "")?;
        Ok(spec)
    }

    /// Make the relative files relative to `base` (the scenario file's directory).
    pub fn resolve(&mut self, base: &Path) {
        let fix = |p: &mut Option<PathBuf>| {
            if let Some(f) = p
                && f.is_relative()
            {
                *f = base.join(&*f);
            }
        };
        fix(&mut self.security.certificate);
        fix(&mut self.security.private_key);
        fix(&mut self.security.trusted_server_certs);
        if let Some(u) = &mut self.user {
            fix(&mut u.password_file);
        }
    }

    /// Check the map; `at` is the dotted path of the table (`plant.opcua`, or empty).
    pub fn validate(&self, origin: &str, at: &str) -> Result<(), ConfigError> {
        let t = Table { origin, at };
        self.validate_link(&t)?;
        self.validate_limits(&t)?;
        validate_node(&t, "y", &self.y)?;
        validate_node(&t, "u", &self.u)?;
        if let Some(tp) = self.y.data_type {
            return t.invalid(
                "y.type",
                format!("{:?}", tp.as_str().to_lowercase()),
                "is read from the node: give it for u only",
            );
        }
        let Some(u_type) = self.u.data_type else {
            return t.invalid(
                "u.type",
                "(missing)",
                "the node's data type: double | float | int16",
            );
        };
        if u_type == NodeType::Int16 {
            for (name, v) in [("u_min", self.u_min), ("u_max", self.u_max)] {
                let raw = self.u.to_raw(v).round();
                if !(f64::from(i16::MIN)..=f64::from(i16::MAX)).contains(&raw) {
                    return t.invalid(
                        name,
                        v,
                        &format!(
                            "is {raw} as an Int16 with u.scale = {} and u.offset = {}: the node holds -32768..=32767",
                            self.u.scale, self.u.offset
                        ),
                    );
                }
            }
        }
        if let Some(h) = &self.heartbeat {
            check_node_id(&t, "heartbeat.node", &h.node)?;
            for (name, n) in [("y.node", &self.y.node), ("u.node", &self.u.node)] {
                if n.trim() == h.node.trim() {
                    return t.invalid(
                        "heartbeat.node",
                        format!("{:?}", h.node),
                        &format!("is also {name}: the heartbeat needs a node of its own"),
                    );
                }
            }
        }
        if self.y.node.trim() == self.u.node.trim() {
            return t.invalid(
                "u.node",
                format!("{:?}", self.u.node),
                "is also y.node: y and u need nodes of their own",
            );
        }
        self.validate_security(&t)?;
        self.validate_user(&t)
    }

    fn validate_link(&self, t: &Table) -> Result<(), ConfigError> {
        let e = self.endpoint.trim();
        let rest = e.strip_prefix("opc.tcp://").unwrap_or("");
        let host = rest.split('/').next().unwrap_or("");
        if rest.is_empty() || host.is_empty() || e.chars().any(char::is_whitespace) {
            return t.invalid(
                "endpoint",
                format!("{:?}", self.endpoint),
                "must be an OPC UA endpoint URL, opc.tcp://host:port[/path]",
            );
        }
        for (name, v) in [
            ("timeout_ms", Some(self.timeout_ms)),
            ("connect_timeout_ms", Some(self.connect_timeout_ms)),
            ("backoff_initial_ms", Some(self.backoff_initial_ms)),
            ("backoff_max_ms", Some(self.backoff_max_ms)),
            ("max_age_ms", self.max_age_ms),
        ] {
            let Some(v) = v else { continue };
            if !(v.is_finite() && v > 0.0) {
                return t.invalid(name, v, "must be a positive number of ms");
            }
            if v > MAX_LINK_MS {
                return t.invalid(
                    name,
                    v,
                    &format!("at most {MAX_LINK_MS} ms (MAX_LINK_MS, one day)"),
                );
            }
        }
        if self.backoff_max_ms < self.backoff_initial_ms {
            return t.invalid(
                "backoff_max_ms",
                self.backoff_max_ms,
                &format!(
                    "must be >= backoff_initial_ms = {} (backoff_max_ms defaults to {DEFAULT_BACKOFF_MAX_MS} ms)",
                    self.backoff_initial_ms
                ),
            );
        }
        if self.application_uri.trim().is_empty() {
            return t.invalid(
                "application_uri",
                "\"\"",
                "must be a URI (the client certificate's)",
            );
        }
        Ok(())
    }

    fn validate_limits(&self, t: &Table) -> Result<(), ConfigError> {
        for (name, v) in [("u_min", self.u_min), ("u_max", self.u_max)] {
            if !v.is_finite() {
                return t.invalid(name, v, "must be finite");
            }
        }
        if self.u_min >= self.u_max {
            return t.invalid(
                "u_min",
                self.u_min,
                &format!("must be < u_max = {}", self.u_max),
            );
        }
        Ok(())
    }

    fn validate_security(&self, t: &Table) -> Result<(), ConfigError> {
        let s = &self.security;
        let mode = s.effective_mode();
        match (s.policy, mode) {
            (Policy::None, Mode::None) => {
                for (name, set) in [
                    ("certificate", s.certificate.is_some()),
                    ("private_key", s.private_key.is_some()),
                    ("trusted_server_certs", s.trusted_server_certs.is_some()),
                    ("server_thumbprint", s.server_thumbprint.is_some()),
                ] {
                    if set {
                        return t.invalid(
                            &format!("security.{name}"),
                            "(set)",
                            "is used only with policy = \"basic256sha256\"",
                        );
                    }
                }
                Ok(())
            }
            (Policy::None, m) => t.invalid(
                "security.mode",
                format!("{m:?}"),
                "policy \"none\" has mode \"none\" only; sign or sign_and_encrypt need policy = \"basic256sha256\"",
            ),
            (_, Mode::None) => t.invalid(
                "security.mode",
                "\"none\"",
                "policy \"basic256sha256\" needs mode \"sign\" or \"sign_and_encrypt\"",
            ),
            (_, _) => {
                if s.certificate.is_none() {
                    return t.invalid(
                        "security.certificate",
                        "(missing)",
                        "a signed connection needs the client's certificate (DER or PEM)",
                    );
                }
                if s.private_key.is_none() {
                    return t.invalid(
                        "security.private_key",
                        "(missing)",
                        "a signed connection needs the client's private key (PEM)",
                    );
                }
                match (&s.trusted_server_certs, &s.server_thumbprint) {
                    (None, None) => t.invalid(
                        "security.trusted_server_certs",
                        "(missing)",
                        "say which server certificate to trust: a directory of them, or server_thumbprint",
                    ),
                    (Some(_), Some(_)) => t.invalid(
                        "security.server_thumbprint",
                        "(set)",
                        "give trusted_server_certs or server_thumbprint, not both",
                    ),
                    (None, Some(tp)) => {
                        let hex: String = tp.chars().filter(|c| *c != ':').collect();
                        if hex.len() != 40 || !hex.chars().all(|c| c.is_ascii_hexdigit()) {
                            return t.invalid(
                                "security.server_thumbprint",
                                format!("{tp:?}"),
                                "must be a SHA-1 thumbprint: 40 hex digits (colons allowed)",
                            );
                        }
                        Ok(())
                    }
                    (Some(_), None) => Ok(()),
                }
            }
        }
    }

    fn validate_user(&self, t: &Table) -> Result<(), ConfigError> {
        let Some(u) = &self.user else { return Ok(()) };
        if u.name.trim().is_empty() {
            return t.invalid("user.name", "\"\"", "must name the user");
        }
        match (&u.password_file, &u.password_env) {
            (None, None) => t.invalid(
                "user.password_file",
                "(missing)",
                "give password_file or password_env (the password never goes into the scenario)",
            ),
            (Some(_), Some(_)) => t.invalid(
                "user.password_env",
                "(set)",
                "give password_file or password_env, not both",
            ),
            (None, Some(v)) if v.is_empty() || v.contains('=') || v.contains('\0') => t.invalid(
                "user.password_env",
                format!("{v:?}"),
                "must be the name of an environment variable",
            ),
            _ => Ok(()),
        }
    }

    /// The password of the user: the first line of `password_file`, or `password_env`'s
    /// value. `Err` names the field and what is wrong (the password itself is never shown).
    pub fn password(&self) -> Result<Option<String>, String> {
        let Some(u) = &self.user else { return Ok(None) };
        if let Some(f) = &u.password_file {
            let text = std::fs::read_to_string(f)
                .map_err(|e| format!("user.password_file {}: {e}", f.display()))?;
            return Ok(Some(text.lines().next().unwrap_or("").to_string()));
        }
        if let Some(v) = &u.password_env {
            return std::env::var(v)
                .map(Some)
                .map_err(|_| format!("user.password_env {v}: the variable is not set"));
        }
        Ok(None)
    }
}

fn check_node_id(t: &Table, field: &str, node: &str) -> Result<(), ConfigError> {
    let n = node.trim();
    if n.chars().count() > MAX_NODE_ID_CHARS {
        return t.invalid(
            field,
            format!("({} characters)", n.chars().count()),
            &format!("at most {MAX_NODE_ID_CHARS} characters (MAX_NODE_ID_CHARS)"),
        );
    }
    let body = match n.strip_prefix("ns=") {
        Some(rest) => match rest.split_once(';') {
            Some((ns, body)) if ns.parse::<u16>().is_ok() => body,
            _ => "",
        },
        None => n,
    };
    let ok = match body.split_at_checked(2) {
        Some(("i=", v)) => v.parse::<u32>().is_ok(),
        Some(("s=", v)) => !v.is_empty(),
        Some(("g=", v)) => v.len() == 36,
        Some(("b=", v)) => !v.is_empty(),
        _ => false,
    };
    if ok {
        Ok(())
    } else {
        t.invalid(
            field,
            format!("{node:?}"),
            "must be an OPC UA node id: [ns=N;]i=NUMBER, s=STRING, g=GUID or b=BASE64",
        )
    }
}

fn validate_node(t: &Table, name: &str, n: &NodeSpec) -> Result<(), ConfigError> {
    check_node_id(t, &format!("{name}.node"), &n.node)?;
    if !(n.scale.is_finite() && n.scale != 0.0) {
        return t.invalid(
            &format!("{name}.scale"),
            n.scale,
            "must be finite and non-zero",
        );
    }
    if !n.offset.is_finite() {
        return t.invalid(&format!("{name}.offset"), n.offset, "must be finite");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const MAP: &str = r#"
endpoint = "opc.tcp://127.0.0.1:4840/hil/cstr"
u_min = -2.0
u_max = 8.0
[y]
node = "ns=2;s=Reactor.Temperature"
[u]
node = "ns=2;s=Reactor.Cooling"
type = "double"
[heartbeat]
node = "ns=2;s=Reactor.Heartbeat"
"#;

    fn err(extra: &str, replace: (&str, &str)) -> String {
        let text = MAP.replace(replace.0, replace.1) + extra;
        OpcuaSpec::from_toml_str(&text, "m.toml")
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn a_map_parses_with_its_defaults() {
        let m = OpcuaSpec::from_toml_str(MAP, "m.toml").unwrap();
        assert_eq!(m.timeout_ms, DEFAULT_TIMEOUT_MS);
        assert_eq!(m.security.effective_mode(), Mode::None);
        assert_eq!(m.u.data_type, Some(NodeType::Double));
        assert_eq!(m.application_uri, DEFAULT_APPLICATION_URI);
        assert!(m.user.is_none() && m.max_age_ms.is_none());
    }

    #[test]
    fn every_refusal_names_the_field_and_the_value() {
        for (extra, replace, want) in [
            (
                "",
                ("opc.tcp://127", "http://127"),
                "field `endpoint` = \"http://",
            ),
            (
                "",
                ("ns=2;s=Reactor.Cooling", "ns=x;s=C"),
                "field `u.node` = \"ns=x;s=C\"",
            ),
            (
                "",
                ("type = \"double\"", "type = \"int16\"\nscale = 1e-9"),
                "field `u_min` = -2",
            ),
            (
                "",
                ("type = \"double\"\n", ""),
                "field `u.type` = (missing)",
            ),
            (
                "",
                ("u_min = -2.0", "u_min = 9.0"),
                "field `u_min` = 9: must be < u_max = 8",
            ),
            (
                "",
                ("ns=2;s=Reactor.Heartbeat", "ns=2;s=Reactor.Cooling"),
                "field `heartbeat.node`",
            ),
            (
                "[security]\npolicy = \"basic256sha256\"\n",
                ("", ""),
                "field `security.certificate` = (missing)",
            ),
            (
                "[security]\npolicy = \"basic256sha256\"\ncertificate = \"c.der\"\nprivate_key = \"k.pem\"\nserver_thumbprint = \"abc\"\n",
                ("", ""),
                "field `security.server_thumbprint` = \"abc\"",
            ),
            (
                "[security]\nmode = \"sign\"\n",
                ("", ""),
                "field `security.mode` = Sign",
            ),
            (
                "[user]\nname = \"op\"\n",
                ("", ""),
                "field `user.password_file` = (missing)",
            ),
        ] {
            let e = err(extra, replace);
            assert!(e.contains("m.toml") && e.contains(want), "{want}: {e}");
        }
    }

    #[test]
    fn a_negative_timeout_is_refused_with_its_limit() {
        let text = MAP.replace("u_min = -2.0", "u_min = -2.0\ntimeout_ms = -1");
        let e = OpcuaSpec::from_toml_str(&text, "m.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("field `timeout_ms` = -1: must be a positive number of ms"),
            "{e}"
        );
    }

    #[test]
    fn relative_files_are_taken_from_the_scenarios_directory() {
        let text = MAP.to_string()
            + "[security]\npolicy = \"basic256sha256\"\ncertificate = \"pki/c.der\"\nprivate_key = \"/abs/k.pem\"\ntrusted_server_certs = \"pki/trusted\"\n";
        let mut m = OpcuaSpec::from_toml_str(&text, "m.toml").unwrap();
        m.resolve(Path::new("/etc/rig"));
        assert_eq!(
            m.security.certificate.as_deref(),
            Some(Path::new("/etc/rig/pki/c.der"))
        );
        assert_eq!(
            m.security.private_key.as_deref(),
            Some(Path::new("/abs/k.pem"))
        );
        assert_eq!(m.security.effective_mode(), Mode::SignAndEncrypt);
    }
}
