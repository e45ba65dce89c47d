//! Opening a session: the endpoint the map asks for (policy and mode), the server
//! certificate trusted by thumbprint, the client's certificate, the user's identity, and the
//! check of the map's nodes (they exist, with the data types the map says).
//!
//! The library's own reconnects are off (`session_retry_limit(0)` and
//! `disable_reconnects()`): a lost connection ends the session's event loop, and the link
//! opens a new session with its own backoff.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use futures::{StreamExt, TryStreamExt};
use hil_common::opcua_map::{Mode, OpcuaSpec, Policy};
use opcua::client::{Client, ClientBuilder, IdentityToken, Session, SessionPollResult};
use opcua::crypto::{CertificateStore, SecurityPolicy, X509};
use opcua::types::{
    AttributeId, DataTypeId, MessageSecurityMode, NodeId, ReadValueId, StatusCode,
    TimestampsToReturn, Variant,
};
use tokio::task::JoinHandle;

use super::codec::{data_type_name, is_numeric_type, node_id, type_id};

/// How the client authenticates the server and itself, resolved from the map.
#[derive(Clone)]
pub struct Security {
    /// The channel's policy.
    pub policy: SecurityPolicy,
    /// The channel's mode.
    pub mode: MessageSecurityMode,
    /// SHA-1 thumbprints (lower-case hex) of the server certificates to trust (empty with
    /// policy None).
    pub trusted: BTreeSet<String>,
    /// Where they came from, for messages.
    pub trust_source: String,
    /// The user name identity (name, password), or anonymous.
    pub user: Option<(String, String)>,
}

impl std::fmt::Debug for Security {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Security")
            .field("policy", &self.policy)
            .field("mode", &self.mode)
            .field("trusted", &self.trusted)
            .field("user", &self.user.as_ref().map(|(n, _)| n))
            .finish()
    }
}

impl Security {
    /// `Basic256Sha256/SignAndEncrypt, user operator` for logs and reports.
    pub fn label(&self) -> String {
        let who = match &self.user {
            Some((n, _)) => format!("user {n}"),
            None => "anonymous".into(),
        };
        format!("{}/{:?}, {who}", self.policy, self.mode)
    }
}

/// Why the map's security cannot be set up (read before anything connects).
#[derive(Debug, thiserror::Error)]
pub enum SecurityError {
    /// A file of the map cannot be read or is not a certificate.
    #[error("field `plant.opcua.{field}` = {path}: {reason}")]
    File {
        /// The field (`security.certificate`).
        field: &'static str,
        /// The path.
        path: String,
        /// What is wrong.
        reason: String,
    },
    /// The trusted directory holds no certificate.
    #[error(
        "field `plant.opcua.security.trusted_server_certs` = {0}: no certificate (.der, .pem, .crt) in it"
    )]
    NoTrusted(String),
    /// The password cannot be read.
    #[error("{0}")]
    Password(String),
}

fn read_cert(path: &Path) -> Result<X509, String> {
    let bytes = std::fs::read(path).map_err(|e| e.to_string())?;
    let pem = bytes.starts_with(b"-----");
    let cert = if pem {
        X509::from_pem(&bytes)
    } else {
        X509::from_der(&bytes)
    };
    cert.map_err(|e| format!("not an X.509 certificate ({e:?})"))
}

/// The thumbprint of a certificate in the form the map and the reports use.
pub fn thumbprint(cert: &X509) -> String {
    cert.thumbprint().as_hex_string().to_lowercase()
}

impl Security {
    /// No security, anonymous.
    pub fn none() -> Self {
        Self {
            policy: SecurityPolicy::None,
            mode: MessageSecurityMode::None,
            trusted: BTreeSet::new(),
            trust_source: String::new(),
            user: None,
        }
    }

    /// The security a validated map describes: its files read and checked, the password
    /// read.
    pub fn of(spec: &OpcuaSpec) -> Result<Self, SecurityError> {
        let s = &spec.security;
        let (policy, mode) = match (s.policy, s.effective_mode()) {
            (Policy::None, _) | (_, Mode::None) => {
                (SecurityPolicy::None, MessageSecurityMode::None)
            }
            (Policy::Basic256sha256, Mode::Sign) => {
                (SecurityPolicy::Basic256Sha256, MessageSecurityMode::Sign)
            }
            (Policy::Basic256sha256, Mode::SignAndEncrypt) => (
                SecurityPolicy::Basic256Sha256,
                MessageSecurityMode::SignAndEncrypt,
            ),
        };
        let mut trusted = BTreeSet::new();
        let mut trust_source = String::new();
        if policy != SecurityPolicy::None {
            for (field, p) in [
                ("security.certificate", &s.certificate),
                ("security.private_key", &s.private_key),
            ] {
                let p = p.as_deref().unwrap_or(Path::new(""));
                if let Err(e) = std::fs::metadata(p) {
                    return Err(SecurityError::File {
                        field,
                        path: p.display().to_string(),
                        reason: e.to_string(),
                    });
                }
            }
            if let Some(c) = &s.certificate {
                read_cert(c).map_err(|reason| SecurityError::File {
                    field: "security.certificate",
                    path: c.display().to_string(),
                    reason,
                })?;
            }
            if let Some(tp) = &s.server_thumbprint {
                trusted.insert(tp.replace(':', "").to_lowercase());
                trust_source = format!("the pinned thumbprint {tp}");
            }
            if let Some(dir) = &s.trusted_server_certs {
                let shown = dir.display().to_string();
                let entries = std::fs::read_dir(dir).map_err(|e| SecurityError::File {
                    field: "security.trusted_server_certs",
                    path: shown.clone(),
                    reason: e.to_string(),
                })?;
                for e in entries.flatten() {
                    let p = e.path();
                    let ext = p.extension().and_then(|x| x.to_str()).unwrap_or("");
                    if matches!(ext, "der" | "pem" | "crt")
                        && let Ok(c) = read_cert(&p)
                    {
                        trusted.insert(thumbprint(&c));
                    }
                }
                if trusted.is_empty() {
                    return Err(SecurityError::NoTrusted(shown));
                }
                trust_source = format!("the certificates in {shown}");
            }
        }
        let user = match (
            &spec.user,
            spec.password().map_err(SecurityError::Password)?,
        ) {
            (Some(u), Some(p)) => Some((u.name.clone(), p)),
            _ => None,
        };
        Ok(Self {
            policy,
            mode,
            trusted,
            trust_source,
            user,
        })
    }
}

/// The client of one link: its configuration and its private PKI directory (the server
/// certificate trusted by thumbprint is installed there).
pub struct Opener {
    client: Client,
    endpoint: String,
    security: Security,
    pki: PathBuf,
    connect_timeout: Duration,
}

/// Why a session did not open.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{reason}")]
pub struct OpenError {
    /// What happened, in the user's terms.
    pub reason: String,
    /// The server answered and refused (no such endpoint, an untrusted certificate, a
    /// refused identity): trying again will not help until the configuration changes.
    /// `false`: it did not answer in time or the connection failed.
    pub refused: bool,
}

impl OpenError {
    fn down(reason: String) -> Self {
        Self {
            reason,
            refused: false,
        }
    }

    fn refused(reason: String) -> Self {
        Self {
            reason,
            refused: true,
        }
    }
}

/// Where and how long: the endpoint and the client's times.
#[derive(Debug, Clone, Copy)]
pub struct Target<'a> {
    /// The endpoint URL.
    pub endpoint: &'a str,
    /// The client's application URI.
    pub application_uri: &'a str,
    /// Longest time a session open may take, ms.
    pub connect_timeout_ms: f64,
    /// The library's own limit on one request, ms.
    pub request_timeout_ms: f64,
}

/// An open session and the task that drives it (it ends when the connection is lost).
pub struct Connected {
    /// The session.
    pub session: Arc<Session>,
    /// The event loop's task; its output is the status that ended it.
    pub event_loop: JoinHandle<StatusCode>,
}

impl Opener {
    /// A client for `spec`, keeping its PKI under `pki` (created).
    pub fn new(spec: &OpcuaSpec, security: Security, pki: &Path) -> Result<Self, String> {
        let certs = (
            spec.security.certificate.as_deref(),
            spec.security.private_key.as_deref(),
        );
        Self::with(
            &Target {
                endpoint: spec.endpoint.trim(),
                application_uri: &spec.application_uri,
                connect_timeout_ms: spec.connect_timeout_ms,
                request_timeout_ms: spec.connect_timeout_ms.max(spec.timeout_ms),
            },
            certs,
            security,
            pki,
        )
    }

    /// A client for `target`, with the client certificate and key `certs` (used when the
    /// policy is not None), keeping its PKI under `pki`.
    pub fn with(
        target: &Target,
        certs: (Option<&Path>, Option<&Path>),
        security: Security,
        pki: &Path,
    ) -> Result<Self, String> {
        let ms = |v: f64| Duration::from_secs_f64(v / 1e3);
        let mut b = ClientBuilder::new()
            .application_name("hil-plant")
            .application_uri(target.application_uri)
            .product_uri("urn:hil")
            .pki_dir(pki)
            .create_sample_keypair(false)
            .trust_server_certs(false)
            .verify_server_certs(true)
            .session_retry_limit(0)
            .keep_alive_interval(Duration::from_secs(5))
            .request_timeout(ms(target.request_timeout_ms))
            .session_timeout(60_000);
        if security.policy != SecurityPolicy::None {
            let abs = |p: Option<&Path>| {
                let p = p.unwrap_or(Path::new(""));
                std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf())
            };
            b = b
                .certificate_path(abs(certs.0))
                .private_key_path(abs(certs.1));
        }
        let client = b.client().map_err(|e| e.join("; "))?;
        Ok(Self {
            client,
            endpoint: target.endpoint.to_string(),
            security,
            pki: pki.to_path_buf(),
            connect_timeout: ms(target.connect_timeout_ms),
        })
    }

    /// The security in use.
    pub fn security(&self) -> &Security {
        &self.security
    }

    /// Open a session within the connect timeout; `Err` says why not (refused, no such
    /// endpoint, an untrusted certificate, a refused identity).
    pub async fn open(&self) -> Result<Connected, OpenError> {
        match tokio::time::timeout(self.connect_timeout, self.open_inner()).await {
            Ok(r) => r,
            Err(_) => Err(OpenError::down(format!(
                "no session within connect_timeout_ms = {}",
                self.connect_timeout.as_millis()
            ))),
        }
    }

    async fn open_inner(&self) -> Result<Connected, OpenError> {
        let s = &self.security;
        let eps = self
            .client
            .get_server_endpoints_from_url(self.endpoint.as_str())
            .await
            .map_err(|e| {
                let code = e.status();
                let hint = if code == StatusCode::BadCommunicationError
                    || code == StatusCode::BadConnectionClosed
                    || code == StatusCode::BadNotConnected
                {
                    " (nothing answers there: the server is down, or the host or port is wrong)"
                } else {
                    ""
                };
                OpenError::down(format!(
                    "cannot connect to {}: GetEndpoints: {}{hint}",
                    self.endpoint,
                    status_text(code)
                ))
            })?;
        let ep = Client::find_matching_endpoint(&eps, &self.endpoint, s.policy, s.mode)
            .ok_or_else(|| {
                let offered: Vec<String> = eps
                    .iter()
                    .map(|e| {
                        format!(
                            "{}/{:?}",
                            SecurityPolicy::from_uri(e.security_policy_uri.as_ref()),
                            e.security_mode
                        )
                    })
                    .collect();
                OpenError::refused(format!(
                    "the server offers no {}/{:?} endpoint at {} (it offers {})",
                    s.policy,
                    s.mode,
                    self.endpoint,
                    offered.join(", ")
                ))
            })?;
        if s.policy != SecurityPolicy::None {
            let der = ep.server_certificate.value.clone().unwrap_or_default();
            let cert = X509::from_der(&der).map_err(|e| {
                OpenError::refused(format!("the server's certificate does not parse ({e:?})"))
            })?;
            let tp = thumbprint(&cert);
            if !s.trusted.contains(&tp) {
                return Err(OpenError::refused(format!(
                    "the server's certificate {} (SHA-1 {tp}) is not trusted: it is not among {}",
                    cert.subject_name(),
                    s.trust_source
                )));
            }
            install_trusted(&self.pki, &cert, &der).map_err(OpenError::down)?;
        }
        let identity = match &s.user {
            None => IdentityToken::Anonymous,
            Some((u, p)) => IdentityToken::new_user_name(u.clone(), p.clone()),
        };
        let (session, event_loop) = self
            .client
            .session_builder()
            .with_endpoints(eps.clone())
            .connect_to_endpoint_directly(ep)
            .map_err(|e| OpenError::refused(e.to_string()))?
            .user_identity_token(identity)
            .build(self.client.certificate_store().clone())
            .map_err(|e| OpenError::refused(e.to_string()))?;
        let mut stream = Box::pin(event_loop.enter());
        loop {
            match stream.try_next().await {
                Ok(Some(SessionPollResult::Reconnected(_))) => break,
                Ok(Some(_)) => {}
                Ok(None) => {
                    return Err(OpenError::down(
                        "the connection closed while the session opened".into(),
                    ));
                }
                Err(code) => return Err(explain(code, s)),
            }
        }
        session.disable_reconnects();
        let event_loop = tokio::spawn(async move {
            loop {
                match stream.next().await {
                    None => break StatusCode::BadConnectionClosed,
                    Some(Err(c)) | Some(Ok(SessionPollResult::ConnectionLost(c))) => break c,
                    Some(Ok(_)) => {}
                }
            }
        });
        Ok(Connected {
            session,
            event_loop,
        })
    }
}

/// The store looks for `trusted/<CN> [<thumbprint>].der` and refuses a certificate still
/// in `rejected/`: install it under that name and clear it from there.
fn install_trusted(pki: &Path, cert: &X509, der: &[u8]) -> Result<(), String> {
    let name = CertificateStore::cert_file_name(cert);
    let dir = pki.join("trusted");
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    std::fs::write(dir.join(&name), der).map_err(|e| format!("{}: {e}", dir.display()))?;
    let _ = std::fs::remove_file(pki.join("rejected").join(&name));
    Ok(())
}

/// A status code with its name and number.
pub fn status_text(s: StatusCode) -> String {
    format!("{s} (0x{:08X})", s.bits())
}

/// What a failed session open means, in the user's terms.
fn explain(code: StatusCode, s: &Security) -> OpenError {
    let hint = if code == StatusCode::BadUserAccessDenied
        || code == StatusCode::BadIdentityTokenRejected
        || code == StatusCode::BadIdentityTokenInvalid
    {
        match &s.user {
            Some((n, _)) => {
                format!(": the server refused user {n} (wrong password, or not allowed)")
            }
            None => ": the server refused an anonymous session (give a [plant.opcua.user])".into(),
        }
    } else if code == StatusCode::BadCertificateUntrusted
        || code == StatusCode::BadSecurityChecksFailed
        || code == StatusCode::BadCertificateInvalid
    {
        ": the server does not trust the client's certificate (add it to the server's trusted certificates)".into()
    } else if code == StatusCode::BadCertificateUriInvalid {
        ": the client certificate's URI is not application_uri".into()
    } else if code == StatusCode::BadCertificateHostNameInvalid {
        ": the server certificate does not name the endpoint's host".into()
    } else {
        return OpenError::down(format!("no session: {}", status_text(code)));
    };
    OpenError::refused(format!("session refused: {}{hint}", status_text(code)))
}

/// A node of the map that is not what the map says.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("field `plant.opcua.{field}` = {node:?}: {reason}")]
pub struct NodeMismatch {
    /// `y.node`, `u.node`, `heartbeat.node`.
    pub field: &'static str,
    /// The node id.
    pub node: String,
    /// What the server says.
    pub reason: String,
}

/// Check that the map's nodes exist with the expected data types: y numeric, u of its
/// `type`, the heartbeat UInt16. `Err(Ok(_))`: a node is wrong (a configuration error);
/// `Err(Err(_))`: the read failed (a link error).
pub async fn check_nodes(
    session: &Session,
    spec: &OpcuaSpec,
) -> Result<(), Result<NodeMismatch, String>> {
    let mut nodes: Vec<(&'static str, &str)> = vec![
        ("y.node", spec.y.node.as_str()),
        ("u.node", spec.u.node.as_str()),
    ];
    if let Some(h) = &spec.heartbeat {
        nodes.push(("heartbeat.node", h.node.as_str()));
    }
    let mut ids = Vec::new();
    for (field, n) in &nodes {
        let id = node_id(n).map_err(|e| {
            Ok(NodeMismatch {
                field,
                node: n.to_string(),
                reason: e.reason,
            })
        })?;
        ids.push(ReadValueId::new(id, AttributeId::DataType));
    }
    let answers = session
        .read(&ids, TimestampsToReturn::Neither, 0.0)
        .await
        .map_err(|e| {
            Err(format!(
                "read of the nodes' data types: {}",
                status_text(e.status())
            ))
        })?;
    for ((field, n), dv) in nodes.iter().zip(answers) {
        let mismatch = |reason: String| {
            Err(Ok(NodeMismatch {
                field,
                node: n.to_string(),
                reason,
            }))
        };
        let status = dv.status();
        if !status.is_good() {
            let why = if status == StatusCode::BadNodeIdUnknown {
                "the server has no such node".to_string()
            } else {
                format!(
                    "the server answers {} for its data type",
                    status_text(status)
                )
            };
            return mismatch(why);
        }
        let Some(Variant::NodeId(t)) = dv.value else {
            return mismatch("the server gives no data type for it".into());
        };
        let t: NodeId = *t;
        let ok = match *field {
            "y.node" => is_numeric_type(&t),
            "u.node" => spec.u.data_type.is_some_and(|u| t == type_id(u)),
            _ => t == DataTypeId::UInt16,
        };
        if !ok {
            let want = match *field {
                "y.node" => "a numeric type".to_string(),
                "u.node" => format!(
                    "{} (u.type)",
                    spec.u.data_type.map(|u| u.as_str()).unwrap_or("?")
                ),
                _ => "UInt16".to_string(),
            };
            return mismatch(format!(
                "the node's data type is {}, expected {want}",
                data_type_name(&t)
            ));
        }
    }
    Ok(())
}
