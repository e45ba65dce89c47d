//! Looking at a server by hand (`hil probe opc.tcp://…`): read nodes once with their data
//! type, value, status and timestamps; list the children of a node. Nothing is written.

use std::time::{Duration, Instant};

use opcua::types::{
    AttributeId, BrowseDescription, BrowseDirection, BrowseResultMask, DataValue, NodeClass,
    NodeId, ReadValueId, ReferenceTypeId, TimestampsToReturn, Variant,
};

use super::codec::data_type_name;
use super::session::{Connected, Opener, status_text};

/// One node as read.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeRead {
    /// The node id.
    pub node: NodeId,
    /// Its data type's name (`Double`), or why it could not be read.
    pub data_type: String,
    /// The value (`Double(0.25)`), empty when the read failed.
    pub value: String,
    /// The value as a number, when it is one.
    pub number: Option<f64>,
    /// The status code of the value's read, with its number.
    pub status: String,
    /// Whether it is Good.
    pub good: bool,
    /// The source timestamp (RFC 3339), if any.
    pub source_timestamp: Option<String>,
    /// The server timestamp (RFC 3339), if any.
    pub server_timestamp: Option<String>,
}

/// One child of a browsed node.
#[derive(Debug, Clone, PartialEq)]
pub struct Child {
    /// The node id.
    pub node: String,
    /// The browse name (`2:Temperature`).
    pub browse_name: String,
    /// The node class (`Variable`, `Object`).
    pub class: String,
    /// A variable's data type name.
    pub data_type: Option<String>,
}

/// A session opened for looking.
pub struct Inspector {
    runtime: tokio::runtime::Runtime,
    conn: Connected,
    timeout: Duration,
}

impl Inspector {
    /// Open a session with `opener` (within its connect timeout); `timeout` bounds each
    /// request after that.
    pub fn open(opener: &Opener, timeout: Duration) -> Result<Self, String> {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .enable_all()
            .build()
            .map_err(|e| e.to_string())?;
        let conn = runtime.block_on(opener.open()).map_err(|e| e.reason)?;
        Ok(Self {
            runtime,
            conn,
            timeout,
        })
    }

    async fn read_attrs(
        &self,
        ids: Vec<ReadValueId>,
        ts: TimestampsToReturn,
    ) -> Result<Vec<DataValue>, String> {
        match tokio::time::timeout(self.timeout, self.conn.session.read(&ids, ts, 0.0)).await {
            Ok(Ok(v)) => Ok(v),
            Ok(Err(e)) => Err(format!("read failed: {}", status_text(e.status()))),
            Err(_) => Err(format!("no answer within {} ms", self.timeout.as_millis())),
        }
    }

    /// Read the value and the data type of every node in one Read request each; returns
    /// them and the round trip of the value read.
    pub fn read(&self, nodes: &[NodeId]) -> Result<(Vec<NodeRead>, Duration), String> {
        self.runtime.block_on(async {
            let t0 = Instant::now();
            let values = self
                .read_attrs(
                    nodes.iter().map(ReadValueId::from).collect(),
                    TimestampsToReturn::Both,
                )
                .await?;
            let took = t0.elapsed();
            let types = self
                .read_attrs(
                    nodes
                        .iter()
                        .map(|n| ReadValueId::new(n.clone(), AttributeId::DataType))
                        .collect(),
                    TimestampsToReturn::Neither,
                )
                .await?;
            let out = nodes
                .iter()
                .zip(values.into_iter().zip(types))
                .map(|(n, (v, t))| {
                    let data_type = match (&t.value, t.status()) {
                        (Some(Variant::NodeId(id)), s) if s.is_good() => data_type_name(id),
                        (_, s) => status_text(s),
                    };
                    let status = v.status();
                    NodeRead {
                        node: n.clone(),
                        data_type,
                        value: v
                            .value
                            .as_ref()
                            .map(|x| format!("{x:?}"))
                            .unwrap_or_default(),
                        number: v.value.as_ref().and_then(super::codec::numeric),
                        status: status_text(status),
                        good: status.is_good(),
                        source_timestamp: v.source_timestamp.map(|t| t.to_rfc3339()),
                        server_timestamp: v.server_timestamp.map(|t| t.to_rfc3339()),
                    }
                })
                .collect();
            Ok((out, took))
        })
    }

    /// The children of `node` (hierarchical references, forward), with each variable's
    /// data type.
    pub fn browse(&self, node: &NodeId) -> Result<Vec<Child>, String> {
        self.runtime.block_on(async {
            let bd = BrowseDescription {
                node_id: node.clone(),
                browse_direction: BrowseDirection::Forward,
                reference_type_id: ReferenceTypeId::HierarchicalReferences.into(),
                include_subtypes: true,
                node_class_mask: 0,
                result_mask: BrowseResultMask::All as u32,
            };
            let res = match tokio::time::timeout(
                self.timeout,
                self.conn.session.browse(&[bd], 1000, None),
            )
            .await
            {
                Ok(Ok(r)) => r,
                Ok(Err(e)) => return Err(format!("browse failed: {}", status_text(e.status()))),
                Err(_) => return Err(format!("no answer within {} ms", self.timeout.as_millis())),
            };
            let r = res
                .into_iter()
                .next()
                .ok_or_else(|| "the server answered no browse result".to_string())?;
            if !r.status_code.is_good() {
                return Err(format!("browse of {node}: {}", status_text(r.status_code)));
            }
            let refs = r.references.unwrap_or_default();
            let vars: Vec<NodeId> = refs
                .iter()
                .filter(|x| x.node_class == NodeClass::Variable)
                .map(|x| x.node_id.node_id.clone())
                .collect();
            let mut types = if vars.is_empty() {
                Vec::new()
            } else {
                self.read_attrs(
                    vars.iter()
                        .map(|n| ReadValueId::new(n.clone(), AttributeId::DataType))
                        .collect(),
                    TimestampsToReturn::Neither,
                )
                .await?
            }
            .into_iter();
            Ok(refs
                .into_iter()
                .map(|x| {
                    let data_type = (x.node_class == NodeClass::Variable)
                        .then(|| types.next())
                        .flatten()
                        .and_then(|dv| match dv.value {
                            Some(Variant::NodeId(id)) => Some(data_type_name(&id)),
                            _ => None,
                        });
                    Child {
                        node: x.node_id.node_id.to_string(),
                        browse_name: x.browse_name.to_string(),
                        class: format!("{:?}", x.node_class),
                        data_type,
                    }
                })
                .collect())
        })
    }
}

impl Drop for Inspector {
    fn drop(&mut self) {
        let s = self.conn.session.clone();
        let _ = self.runtime.block_on(async move {
            tokio::time::timeout(Duration::from_millis(500), s.disconnect()).await
        });
        self.conn.event_loop.abort();
    }
}
