//! What can go wrong talking to the stack.

use thiserror::Error;

use crate::services::StackNameError;

/// What went wrong talking to the stack.
#[derive(Debug, Error)]
pub enum TransportError {
    /// The stack name is not usable.
    #[error(transparent)]
    Stack(#[from] StackNameError),
    /// The node of this process could not be created.
    #[error("cannot create the iceoryx2 node `{role}` of stack `{stack}`: {reason}")]
    Node {
        /// Stack name.
        stack: String,
        /// Node (process role) name.
        role: String,
        /// iceoryx2's error.
        reason: String,
    },
    /// A service could not be opened or created (e.g. incompatible QoS or type).
    #[error("cannot open or create service `{service}`: {reason}")]
    Service {
        /// Full service name.
        service: String,
        /// iceoryx2's error.
        reason: String,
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
    #[error("service `{service}` admits {max} subscriber(s) and already has them")]
    SubscriberLimit {
        /// Full service name.
        service: String,
        /// The service's limit.
        max: usize,
    },
    /// A port (publisher, subscriber, notifier, listener) could not be created.
    #[error("cannot create the {port} of `{service}`: {reason}")]
    Port {
        /// Full service name.
        service: String,
        /// Which kind of port.
        port: &'static str,
        /// iceoryx2's error.
        reason: String,
    },
    /// Loaning, sending or notifying failed.
    #[error("cannot send on `{service}`: {reason}")]
    Send {
        /// Full service name.
        service: String,
        /// iceoryx2's error.
        reason: String,
    },
    /// Receiving failed.
    #[error("cannot receive on `{service}`: {reason}")]
    Receive {
        /// Full service name.
        service: String,
        /// iceoryx2's error.
        reason: String,
    },
    /// Creating or running a WaitSet failed.
    #[error("cannot wait for events: {0}")]
    Wait(String),
    /// Listing or cleaning the nodes of a stack failed.
    #[error("cannot list the iceoryx2 nodes of stack `{stack}`: {reason}")]
    Nodes {
        /// Stack name.
        stack: String,
        /// iceoryx2's error.
        reason: String,
    },
    /// A service's existence could not be queried.
    #[error("cannot query service `{service}`: {reason}")]
    Query {
        /// Full service name.
        service: String,
        /// iceoryx2's error.
        reason: String,
    },
    /// A signal handler could not be installed.
    #[error("cannot install the handler of signal {signal}: {reason}")]
    Signal {
        /// Signal number.
        signal: i32,
        /// OS error.
        reason: String,
    },
}
