//! The Zenoh session of a bridge: its configuration from the [`BridgeOptions`].
//!
//! Starting from `--zenoh-config` (or Zenoh's defaults), the bridge sets:
//!
//! - mode `peer`, the given `listen` and `connect` endpoints; multicast and gossip
//!   scouting **off** (a bridge talks only to the endpoints it is given, never to whatever
//!   answers on the LAN; a `--zenoh-config` may turn scouting back on);
//! - connecting does not block the start and never gives up (`connect/timeout_ms = -1`
//!   with `exit_on_failure = false`: Zenoh connects in the background; a timeout of 0 would
//!   mean one try and no retry): the endpoints are retried every 0.25 s, up to 1 s apart,
//!   also after a link was lost, so a peer started later, or a cable plugged back, is
//!   picked up;
//! - a link lease of 1 s with 4 keep-alives per lease: a cut link is noticed within about a
//!   second (Zenoh's default, 10 s, is 33 periods of the paper's loop);
//! - TLS files from the options (`transport/link/tls/*`), with mutual authentication when
//!   this side has a certificate.

use std::path::Path;

use thiserror::Error;
use zenoh::{Config, Session, Wait};

use crate::options::BridgeOptions;

/// The session could not be opened.
#[derive(Debug, Error)]
pub enum LinkError {
    /// The `--zenoh-config` file could not be read or parsed.
    #[error("--zenoh-config {path}: {why}")]
    ConfigFile {
        /// The file.
        path: String,
        /// What Zenoh said.
        why: String,
    },
    /// A TLS file does not exist.
    #[error("{field} {path}: cannot read it: {why}")]
    TlsFile {
        /// The option.
        field: &'static str,
        /// The file.
        path: String,
        /// The OS error.
        why: String,
    },
    /// Zenoh refused a setting (the key says which).
    #[error("zenoh setting `{key}` = {value}: {why}")]
    Setting {
        /// The configuration key.
        key: String,
        /// Its value.
        value: String,
        /// What Zenoh said.
        why: String,
    },
    /// Opening the session failed (e.g. a listen endpoint in use).
    #[error("cannot open the Zenoh session (listen {listen:?}, connect {connect:?}): {why}")]
    Open {
        /// The listen endpoints.
        listen: Vec<String>,
        /// The connect endpoints.
        connect: Vec<String>,
        /// What Zenoh said.
        why: String,
    },
}

fn set(c: &mut Config, key: &str, value: String) -> Result<(), LinkError> {
    c.insert_json5(key, &value).map_err(|e| LinkError::Setting {
        key: key.into(),
        value,
        why: e.to_string(),
    })
}

fn json_list(v: &[String]) -> String {
    serde_json::to_string(v).expect("strings serialize")
}

fn tls_path(field: &'static str, p: &Path) -> Result<String, LinkError> {
    std::fs::metadata(p).map_err(|e| LinkError::TlsFile {
        field,
        path: p.display().to_string(),
        why: e.to_string(),
    })?;
    Ok(serde_json::to_string(&p.display().to_string()).expect("a string serializes"))
}

/// The session's configuration (see the module docs).
pub fn config(o: &BridgeOptions) -> Result<Config, LinkError> {
    let mut c = match &o.zenoh_config {
        Some(p) => Config::from_file(p).map_err(|e| LinkError::ConfigFile {
            path: p.display().to_string(),
            why: e.to_string(),
        })?,
        None => {
            let mut c = Config::default();
            set(&mut c, "scouting/multicast/enabled", "false".into())?;
            set(&mut c, "scouting/gossip/enabled", "false".into())?;
            c
        }
    };
    set(&mut c, "mode", "\"peer\"".into())?;
    if !o.listen.is_empty() {
        set(&mut c, "listen/endpoints", json_list(&o.listen))?;
    }
    if !o.connect.is_empty() {
        set(&mut c, "connect/endpoints", json_list(&o.connect))?;
    }
    set(&mut c, "connect/timeout_ms", "-1".into())?;
    set(&mut c, "connect/exit_on_failure", "false".into())?;
    set(
        &mut c,
        "connect/retry",
        "{period_init_ms: 250, period_max_ms: 1000, period_increase_factor: 2}".into(),
    )?;
    set(
        &mut c,
        "transport/link/tx/lease",
        hil_common::launchfile::LINK_LEASE_MS.to_string(),
    )?;
    set(&mut c, "transport/link/tx/keep_alive", "4".into())?;
    if let Some(ca) = &o.tls.root_ca {
        set(
            &mut c,
            "transport/link/tls/root_ca_certificate",
            tls_path("--tls-root-ca", ca)?,
        )?;
    }
    if let (Some(cert), Some(key)) = (&o.tls.cert, &o.tls.key) {
        let cert = tls_path("--tls-cert", cert)?;
        let key = tls_path("--tls-key", key)?;
        set(
            &mut c,
            "transport/link/tls/listen_certificate",
            cert.clone(),
        )?;
        set(&mut c, "transport/link/tls/listen_private_key", key.clone())?;
        set(&mut c, "transport/link/tls/connect_certificate", cert)?;
        set(&mut c, "transport/link/tls/connect_private_key", key)?;
        set(&mut c, "transport/link/tls/enable_mtls", "true".into())?;
    }
    Ok(c)
}

/// Open the session.
pub fn open(o: &BridgeOptions) -> Result<Session, LinkError> {
    let c = config(o)?;
    zenoh::open(c).wait().map_err(|e| LinkError::Open {
        listen: o.listen.clone(),
        connect: o.connect.clone(),
        why: e.to_string(),
    })
}
