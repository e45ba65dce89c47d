//! What can go wrong talking to the stack.
//!
//! iceoryx2's own error is kept as the [`std::error::Error::source`] of a
//! [`TransportError`]: its own type where a variant wraps only one, a [`SourceError`] where
//! the types vary with the call. The message still ends with iceoryx2's error in its debug
//! form, as before (`cannot send on `hil/demo/sensor`: notify: ...`); `step`, when given,
//! says which call of several failed.

use thiserror::Error;

use iceoryx2::node::NodeListFailure;
use iceoryx2::service::ServiceDetailsError;

use crate::services::StackNameError;

/// iceoryx2's error behind a [`TransportError`] variant that several calls (with different
/// error types) can fail with. Any `E: Error + Send + Sync + 'static` converts with `into()`.
pub type SourceError = Box<dyn std::error::Error + Send + Sync + 'static>;

/// `"<step>: "` for a failed call named `step`, nothing otherwise.
fn step_prefix(step: &Option<String>) -> String {
    step.as_ref().map(|s| format!("{s}: ")).unwrap_or_default()
}

/// What went wrong talking to the stack.
#[derive(Debug, Error)]
pub enum TransportError {
    /// The stack name is not usable.
    #[error(transparent)]
    Stack(#[from] StackNameError),
    /// The node of this process could not be created.
    #[error("cannot create the iceoryx2 node `{role}` of stack `{stack}`: {source:?}")]
    Node {
        /// Stack name.
        stack: String,
        /// Node (process role) name.
        role: String,
        /// iceoryx2's error (an invalid node name, or the creation's failure).
        source: SourceError,
    },
    /// A service could not be opened or created (e.g. incompatible QoS or type).
    #[error("cannot open or create service `{service}`: {}{source:?}", step_prefix(.step))]
    Service {
        /// Full service name.
        service: String,
        /// The call that failed, when it is not `open_or_create` (e.g. `invalid service name`).
        step: Option<String>,
        /// iceoryx2's error.
        source: SourceError,
    },
    /// The service already has as many publishers as it admits.
    #[error(
        "service `{service}` admits {max} publisher(s) and already has them: is another process of this stack running?"
    )]
    PublisherLimit {
        /// Full service name.
        service: String,
        /// The service's limit.
        max: usize,
    },
    /// The service already has as many subscribers as it admits.
    #[error(
        "service `{service}` admits {max} subscribers and all {max} are taken (the loop's own, and on `sensor`, `command` and `stats` one per watcher while it runs: each `hil top`, `hil ls`, progress line; limits in `services::Qos`): close a watcher of this stack and try again"
    )]
    SubscriberLimit {
        /// Full service name.
        service: String,
        /// The service's limit.
        max: usize,
    },
    /// A port (publisher, subscriber, notifier, listener) could not be created.
    #[error("cannot create the {port} of `{service}`: {source:?}")]
    Port {
        /// Full service name.
        service: String,
        /// Which kind of port.
        port: &'static str,
        /// iceoryx2's error (the port builder's of that kind).
        source: SourceError,
    },
    /// Loaning, sending or notifying failed.
    #[error("cannot send on `{service}`: {}{source:?}", step_prefix(.step))]
    Send {
        /// Full service name.
        service: String,
        /// The call that failed when it is not loan or send: `notify`, `update_connections`.
        step: Option<String>,
        /// iceoryx2's error.
        source: SourceError,
    },
    /// Receiving failed.
    #[error("cannot receive on `{service}`: {}{source:?}", step_prefix(.step))]
    Receive {
        /// Full service name.
        service: String,
        /// The call that failed when it is not receive or a listener's wait:
        /// `update_connections`.
        step: Option<String>,
        /// iceoryx2's error.
        source: SourceError,
    },
    /// Creating or running a WaitSet failed.
    #[error("cannot wait for events: {}{source:?}", step_prefix(.step))]
    Wait {
        /// The call that failed when it is not creating or running the WaitSet:
        /// ``attach `<service>` ``.
        step: Option<String>,
        /// iceoryx2's error.
        source: SourceError,
    },
    /// Listing or cleaning the nodes of a stack failed.
    #[error("cannot list the iceoryx2 nodes of stack `{stack}`: {source:?}")]
    Nodes {
        /// Stack name.
        stack: String,
        /// iceoryx2's error.
        source: NodeListFailure,
    },
    /// Listing the services of a stack failed.
    #[error("cannot list the iceoryx2 services of stack `{stack}`: {source:?}")]
    Services {
        /// Stack name.
        stack: String,
        /// iceoryx2's error.
        source: iceoryx2::service::ServiceListError,
    },
    /// A service's existence could not be queried.
    #[error("cannot query service `{service}`: {source:?}")]
    Query {
        /// Full service name.
        service: String,
        /// iceoryx2's error.
        source: ServiceDetailsError,
    },
    /// A signal handler could not be installed.
    #[error("cannot install the handler of signal {signal}: {source}")]
    Signal {
        /// Signal number.
        signal: i32,
        /// OS error.
        source: std::io::Error,
    },
}
