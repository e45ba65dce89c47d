//! Node values ⇄ engineering units: u as the node's data type (Double, Float, Int16 with
//! scale and offset), y from any numeric variant, and node ids from their string form.

use std::str::FromStr;

use hil_common::opcua_map::{NodeSpec, NodeType};
use opcua::types::{DataTypeId, NodeId, Variant};

use crate::field::actuator::Encoding;

/// A node id of the map that does not parse (validation refuses such maps).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("node id {node:?} does not parse: {reason}")]
pub struct BadNodeId {
    /// The id as written.
    pub node: String,
    /// The parser's status.
    pub reason: String,
}

/// Parse a node id (`ns=2;s=Reactor.Temperature`, `ns=2;i=1001`, `i=2258`).
pub fn node_id(s: &str) -> Result<NodeId, BadNodeId> {
    NodeId::from_str(s.trim()).map_err(|e| BadNodeId {
        node: s.to_string(),
        reason: e.to_string(),
    })
}

/// u as written: a value of the node's data type.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NodeValue {
    /// Double.
    Double(f64),
    /// Float.
    Float(f32),
    /// Int16.
    Int16(i16),
}

impl From<NodeValue> for Variant {
    fn from(v: NodeValue) -> Self {
        match v {
            NodeValue::Double(x) => Variant::Double(x),
            NodeValue::Float(x) => Variant::Float(x),
            NodeValue::Int16(x) => Variant::Int16(x),
        }
    }
}

/// The u node's encoding: engineering = value · scale + offset, in the node's data type.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UNode {
    /// The data type.
    pub data_type: NodeType,
    /// Engineering units per unit of the node's value.
    pub scale: f64,
    /// Engineering value of a node value of 0.
    pub offset: f64,
}

impl UNode {
    /// The encoding of a validated map's `u` (its `type` is set).
    pub fn of(spec: &NodeSpec) -> Self {
        Self {
            data_type: spec.data_type.unwrap_or(NodeType::Double),
            scale: spec.scale,
            offset: spec.offset,
        }
    }

    fn value_of(&self, raw: f64) -> Option<NodeValue> {
        match self.data_type {
            NodeType::Double => raw.is_finite().then_some(NodeValue::Double(raw)),
            NodeType::Float => {
                let f = raw as f32;
                f.is_finite().then_some(NodeValue::Float(f))
            }
            NodeType::Int16 => {
                let r = raw.round();
                (f64::from(i16::MIN)..=f64::from(i16::MAX))
                    .contains(&r)
                    .then_some(NodeValue::Int16(r as i16))
            }
        }
    }

    /// The engineering value the device decodes from `v`.
    pub fn decode(&self, v: NodeValue) -> f64 {
        let raw = match v {
            NodeValue::Double(x) => x,
            NodeValue::Float(x) => f64::from(x),
            NodeValue::Int16(x) => f64::from(x),
        };
        raw * self.scale + self.offset
    }
}

impl Encoding for UNode {
    type Encoded = NodeValue;

    fn data_type(&self) -> &'static str {
        self.data_type.as_str()
    }

    /// The node value nearest to `value` whose engineering value lies in `[lo, hi]`: the
    /// rounding of an Int16 or a Float can leave the limits, then the neighbour inside is
    /// taken.
    fn encode_within(&self, value: f64, lo: f64, hi: f64) -> Option<(NodeValue, f64)> {
        let exact = (value - self.offset) / self.scale;
        let mut candidates = vec![exact];
        match self.data_type {
            NodeType::Double => {}
            NodeType::Float => {
                let f = exact as f32;
                candidates.push(f64::from(f.next_up()));
                candidates.push(f64::from(f.next_down()));
            }
            NodeType::Int16 => {
                candidates.push(exact.round() + 1.0);
                candidates.push(exact.round() - 1.0);
            }
        }
        candidates
            .into_iter()
            .filter_map(|raw| self.value_of(raw))
            .map(|v| (v, self.decode(v)))
            .filter(|(_, e)| e.is_finite() && lo <= *e && *e <= hi)
            .min_by(|a, b| (a.1 - value).abs().total_cmp(&(b.1 - value).abs()))
    }
}

/// A numeric variant as f64 (`None` for anything else: empty, a string, an array).
pub fn numeric(v: &Variant) -> Option<f64> {
    Some(match v {
        Variant::Double(x) => *x,
        Variant::Float(x) => f64::from(*x),
        Variant::SByte(x) => f64::from(*x),
        Variant::Byte(x) => f64::from(*x),
        Variant::Int16(x) => f64::from(*x),
        Variant::UInt16(x) => f64::from(*x),
        Variant::Int32(x) => f64::from(*x),
        Variant::UInt32(x) => f64::from(*x),
        Variant::Int64(x) => *x as f64,
        Variant::UInt64(x) => *x as f64,
        _ => return None,
    })
}

/// The name of a standard data type (`Double`), or the id itself.
pub fn data_type_name(id: &NodeId) -> String {
    match id.as_data_type_id() {
        Ok(t) => format!("{t:?}"),
        Err(_) => id.to_string(),
    }
}

/// Whether a y node of data type `id` holds a number the plant can read.
pub fn is_numeric_type(id: &NodeId) -> bool {
    matches!(
        id.as_data_type_id(),
        Ok(DataTypeId::Double
            | DataTypeId::Float
            | DataTypeId::SByte
            | DataTypeId::Byte
            | DataTypeId::Int16
            | DataTypeId::UInt16
            | DataTypeId::Int32
            | DataTypeId::UInt32
            | DataTypeId::Int64
            | DataTypeId::UInt64)
    )
}

/// The standard data type id of u's node type.
pub fn type_id(t: NodeType) -> DataTypeId {
    match t {
        NodeType::Double => DataTypeId::Double,
        NodeType::Float => DataTypeId::Float,
        NodeType::Int16 => DataTypeId::Int16,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn string_numeric_and_default_namespace_ids_parse() {
        assert_eq!(node_id("ns=2;i=1001").unwrap(), NodeId::new(2, 1001u32));
        assert_eq!(
            node_id(" ns=2;s=Reactor.Temperature ").unwrap(),
            NodeId::new(2, "Reactor.Temperature")
        );
        assert_eq!(node_id("i=2258").unwrap(), NodeId::new(0, 2258u32));
        assert!(
            node_id("bogus")
                .unwrap_err()
                .to_string()
                .contains("\"bogus\"")
        );
    }

    #[test]
    fn an_int16_with_scale_stays_inside_the_limits() {
        let u = UNode {
            data_type: NodeType::Int16,
            scale: 0.01,
            offset: 0.0,
        };
        let (v, e) = u.encode_within(-1.234, -2.0, 8.0).unwrap();
        assert_eq!(v, NodeValue::Int16(-123));
        assert!((e + 1.23).abs() < 1e-12);
        // 8.004 rounds to 800.4 → 800 (8.00): inside.
        assert_eq!(
            u.encode_within(8.004, -2.0, 8.0).unwrap().0,
            NodeValue::Int16(800)
        );
        // A limit between two steps: the neighbour inside is taken.
        let (v, e) = u.encode_within(7.996, -2.0, 7.996).unwrap();
        assert_eq!(v, NodeValue::Int16(799));
        assert!(e <= 7.996);
        assert!(
            u.encode_within(400.0, 300.0, 500.0).is_none(),
            "outside Int16"
        );
    }

    #[test]
    fn a_float_is_the_nearest_float_inside_and_a_double_is_exact() {
        let f = UNode {
            data_type: NodeType::Float,
            scale: 1.0,
            offset: 0.0,
        };
        let (v, e) = f.encode_within(0.1, -2.0, 0.1).unwrap();
        assert!(matches!(v, NodeValue::Float(_)) && e <= 0.1);
        let d = UNode {
            data_type: NodeType::Double,
            scale: 2.0,
            offset: 1.0,
        };
        assert_eq!(
            d.encode_within(3.0, -2.0, 8.0),
            Some((NodeValue::Double(1.0), 3.0))
        );
        assert_eq!(Variant::from(NodeValue::Int16(-5)), Variant::Int16(-5));
    }

    #[test]
    fn numeric_variants_read_and_others_do_not() {
        assert_eq!(numeric(&Variant::Double(0.5)), Some(0.5));
        assert_eq!(numeric(&Variant::UInt16(7)), Some(7.0));
        assert_eq!(numeric(&Variant::Empty), None);
        assert_eq!(numeric(&Variant::from("x")), None);
        assert!(is_numeric_type(&DataTypeId::Float.into()));
        assert!(!is_numeric_type(&DataTypeId::String.into()));
        assert_eq!(data_type_name(&DataTypeId::Int16.into()), "Int16");
    }
}
