//! The register map of a Modbus TCP plant: where the measured output `y`, the actuator
//! command `u` and the heartbeat live on the device, how raw registers convert to
//! engineering units, the actuator limits and the link timing.
//!
//! Plain serde data and its validation; the client that uses it is `hil_plant::modbus`.
//! It sits in a scenario's `[plant.modbus]` table (with `[plant] kind = "modbus"`), or at the
//! top level of a map file of its own (for `hil probe`):
//!
//! ```toml
//! host = "192.0.2.10"     # IP address or host name of the PLC / remote I/O
//! port = 502              # optional, default 502 (the Modbus TCP port)
//! unit_id = 1             # optional, default 1
//! timeout_ms = 50         # optional, default 50: one tick's whole exchange (connect included), ms
//! backoff_initial_ms = 100    # optional, default 100: first wait before a reconnect, ms (doubles each failure)
//! backoff_max_ms = 5000       # optional, default 5000: longest wait between reconnects, ms
//! u_min = -2.0            # the actuator never receives less (engineering units of u)
//! u_max = 8.0             # ... nor more
//!
//! [y]                     # measured output (reactor temperature)
//! kind = "input"          # input | holding
//! address = 0             # first register, 0-based protocol address
//! type = "f32"            # u16 | i16 | u32 | i32 | f32
//! word_order = "big"      # 32-bit types: big (high word first) | little; default big
//! scale = 1.0             # engineering = raw · scale + offset; default 1
//! offset = 0.0            # default 0
//!
//! [u]                     # actuator command (cooling jacket); holding only
//! kind = "holding"
//! address = 0
//! type = "f32"
//!
//! [heartbeat]             # optional: one u16 holding register, +1 (wrapping) every tick
//! kind = "holding"
//! address = 10
//! ```
//!
//! Every error names the file, the field (`plant.modbus.u.kind`) and the value.

use serde::{Deserialize, Serialize};

use crate::config::error::{ConfigError, Table};

/// The four Modbus data tables. Only registers carry the 16- and 32-bit values of a map;
/// coils and discrete inputs are named so that a map using them is refused by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RegisterKind {
    /// Input registers (function 4): read-only 16-bit words.
    Input,
    /// Holding registers (functions 3, 6, 16): read-write 16-bit words.
    Holding,
    /// Coils (single read-write bits): refused, a signal needs a register.
    Coil,
    /// Discrete inputs (single read-only bits): refused, a signal needs a register.
    DiscreteInput,
}

impl RegisterKind {
    /// Name as written in files.
    pub fn as_str(self) -> &'static str {
        match self {
            RegisterKind::Input => "input",
            RegisterKind::Holding => "holding",
            RegisterKind::Coil => "coil",
            RegisterKind::DiscreteInput => "discrete_input",
        }
    }
}

/// How the raw registers of a signal encode its value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DataType {
    /// One register, unsigned 0..=65535.
    U16,
    /// One register, two's complement −32768..=32767.
    I16,
    /// Two registers, unsigned.
    U32,
    /// Two registers, two's complement.
    I32,
    /// Two registers, IEEE 754 single precision.
    F32,
}

impl DataType {
    /// Registers (16-bit words) the type occupies.
    pub fn words(self) -> u16 {
        match self {
            DataType::U16 | DataType::I16 => 1,
            DataType::U32 | DataType::I32 | DataType::F32 => 2,
        }
    }

    /// Name as written in files.
    pub fn as_str(self) -> &'static str {
        match self {
            DataType::U16 => "u16",
            DataType::I16 => "i16",
            DataType::U32 => "u32",
            DataType::I32 => "i32",
            DataType::F32 => "f32",
        }
    }

    /// Smallest and largest raw value the type holds (f32: its finite range).
    pub fn raw_range(self) -> (f64, f64) {
        match self {
            DataType::U16 => (0.0, f64::from(u16::MAX)),
            DataType::I16 => (f64::from(i16::MIN), f64::from(i16::MAX)),
            DataType::U32 => (0.0, f64::from(u32::MAX)),
            DataType::I32 => (f64::from(i32::MIN), f64::from(i32::MAX)),
            DataType::F32 => (f64::from(f32::MIN), f64::from(f32::MAX)),
        }
    }
}

/// Order of the two registers of a 32-bit value (the bytes within a register are always
/// big-endian, as the protocol sends them).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum WordOrder {
    /// High word at the lower address (Modicon convention, "ABCD").
    #[default]
    Big,
    /// Low word at the lower address ("CDAB").
    Little,
}

/// One analog signal on the device.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SignalSpec {
    /// Which table.
    pub kind: RegisterKind,
    /// First register, 0-based protocol address (register 40001 of a manual is address 0).
    pub address: u16,
    /// Encoding of the raw value.
    #[serde(rename = "type")]
    pub data_type: DataType,
    /// Order of the two words of a 32-bit type.
    #[serde(default)]
    pub word_order: WordOrder,
    /// Engineering units per raw count: engineering = raw · scale + offset.
    #[serde(default = "one")]
    pub scale: f64,
    /// Engineering value at raw 0.
    #[serde(default)]
    pub offset: f64,
}

fn one() -> f64 {
    1.0
}

fn default_unit_id() -> u8 {
    1
}

/// Default `port`: 502, the registered Modbus TCP port.
pub const DEFAULT_PORT: u16 = 502;
/// Default `timeout_ms`: 50 ms for one tick's whole exchange with the device.
pub const DEFAULT_TIMEOUT_MS: f64 = 50.0;
/// Default `backoff_initial_ms`: 100 ms before the first reconnect attempt.
pub const DEFAULT_BACKOFF_INITIAL_MS: f64 = 100.0;
/// Default `backoff_max_ms`: 5000 ms at most between two reconnect attempts.
pub const DEFAULT_BACKOFF_MAX_MS: f64 = 5000.0;
/// Largest `timeout_ms`, `backoff_initial_ms` and `backoff_max_ms`: 86,400,000 ms (one
/// day), so that every one converts to a `Duration` and adds to an `Instant`.
pub const MAX_LINK_MS: f64 = 86_400_000.0;

fn default_port() -> u16 {
    DEFAULT_PORT
}
fn default_timeout_ms() -> f64 {
    DEFAULT_TIMEOUT_MS
}
fn default_backoff_initial_ms() -> f64 {
    DEFAULT_BACKOFF_INITIAL_MS
}
fn default_backoff_max_ms() -> f64 {
    DEFAULT_BACKOFF_MAX_MS
}

impl SignalSpec {
    /// Registers `[address, address + words)` it occupies.
    pub fn registers(&self) -> std::ops::Range<u32> {
        let a = u32::from(self.address);
        a..a + u32::from(self.data_type.words())
    }

    /// Engineering value of a raw value.
    pub fn to_engineering(&self, raw: f64) -> f64 {
        raw * self.scale + self.offset
    }

    /// Raw value of an engineering value (the inverse of [`Self::to_engineering`]).
    pub fn to_raw(&self, engineering: f64) -> f64 {
        (engineering - self.offset) / self.scale
    }
}

/// The heartbeat: one u16 holding register the bridge increments (wrapping) every tick, so
/// that the device can tell a live bridge from a frozen one.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HeartbeatSpec {
    /// Which table (must be `holding`).
    pub kind: RegisterKind,
    /// The register, 0-based protocol address.
    pub address: u16,
}

/// A Modbus TCP plant: device address, register map, actuator limits and link timing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModbusSpec {
    /// IP address or host name of the device.
    pub host: String,
    /// TCP port; optional, default 502 ([`DEFAULT_PORT`], the standard one).
    #[serde(default = "default_port")]
    pub port: u16,
    /// Unit identifier (slave id) in every request header; optional, default 1.
    #[serde(default = "default_unit_id")]
    pub unit_id: u8,
    /// Longest time one tick may spend on the device (connect, write, read, heartbeat), ms;
    /// optional, default 50 ms ([`DEFAULT_TIMEOUT_MS`]).
    #[serde(default = "default_timeout_ms")]
    pub timeout_ms: f64,
    /// Wait before the first reconnect attempt after a failure, ms; doubles per failure;
    /// optional, default 100 ms ([`DEFAULT_BACKOFF_INITIAL_MS`]).
    #[serde(default = "default_backoff_initial_ms")]
    pub backoff_initial_ms: f64,
    /// Longest wait between two reconnect attempts, ms; optional, default 5000 ms
    /// ([`DEFAULT_BACKOFF_MAX_MS`]).
    #[serde(default = "default_backoff_max_ms")]
    pub backoff_max_ms: f64,
    /// Lowest command the actuator may receive, engineering units of u.
    pub u_min: f64,
    /// Highest command the actuator may receive, engineering units of u.
    pub u_max: f64,
    /// The measured output.
    pub y: SignalSpec,
    /// The actuator command.
    pub u: SignalSpec,
    /// The heartbeat register; optional: many devices have none (the bridge then says, once,
    /// that the device cannot notice a dead bridge).
    #[serde(default)]
    pub heartbeat: Option<HeartbeatSpec>,
}

impl ModbusSpec {
    /// Parse and validate a map file whose keys are at the top level; `origin` names the file
    /// in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let spec: ModbusSpec = crate::config::error::from_toml(text, origin)?;
        spec.validate(origin, "")?;
        Ok(spec)
    }

    /// Check the map; `at` is the dotted path of the table (`plant.modbus`, or empty).
    pub fn validate(&self, origin: &str, at: &str) -> Result<(), ConfigError> {
        let table = Table { origin, at };
        self.validate_link(&table)?;
        self.validate_limits(&table)?;
        for (name, s) in [("y", &self.y), ("u", &self.u)] {
            s.validate(origin, &table.field(name))?;
        }
        self.validate_written_kinds(&table)?;
        self.validate_raw_limits(&table)?;
        self.validate_no_overlap(&table)
    }

    /// A device to reach (host, port 1..=65535) and positive link times, ms, the longest
    /// backoff no shorter than the first.
    fn validate_link(&self, table: &Table) -> Result<(), ConfigError> {
        if self.host.trim().is_empty() {
            return table.invalid(
                "host",
                format!("{:?}", self.host),
                "must name the device (IP address or host name)",
            );
        }
        if self.port == 0 {
            return table.invalid("port", 0, "must be a TCP port 1..=65535");
        }
        for (name, v) in [
            ("timeout_ms", self.timeout_ms),
            ("backoff_initial_ms", self.backoff_initial_ms),
            ("backoff_max_ms", self.backoff_max_ms),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return table.invalid(name, v, "must be a positive number of ms");
            }
            if v > MAX_LINK_MS {
                return table.invalid(
                    name,
                    v,
                    &format!("at most {MAX_LINK_MS} ms (MAX_LINK_MS, one day)"),
                );
            }
        }
        if self.backoff_max_ms < self.backoff_initial_ms {
            return table.invalid(
                "backoff_max_ms",
                self.backoff_max_ms,
                &format!(
                    "must be >= backoff_initial_ms = {} (backoff_max_ms defaults to {DEFAULT_BACKOFF_MAX_MS} ms)",
                    self.backoff_initial_ms
                ),
            );
        }
        Ok(())
    }

    /// Finite actuator limits (engineering units of u), `u_min < u_max`.
    fn validate_limits(&self, table: &Table) -> Result<(), ConfigError> {
        for (name, v) in [("u_min", self.u_min), ("u_max", self.u_max)] {
            if !v.is_finite() {
                return table.invalid(name, v, "must be finite");
            }
        }
        if self.u_min >= self.u_max {
            return table.invalid(
                "u_min",
                self.u_min,
                &format!("must be < u_max = {}", self.u_max),
            );
        }
        Ok(())
    }

    /// The actuator and the heartbeat are written: both must be holding registers.
    fn validate_written_kinds(&self, table: &Table) -> Result<(), ConfigError> {
        if self.u.kind != RegisterKind::Holding {
            return table.invalid(
                "u.kind",
                format!("{:?}", self.u.kind.as_str()),
                "the actuator is written: it must be a holding register (input registers are read-only)",
            );
        }
        match self.heartbeat.map(|h| h.kind) {
            None | Some(RegisterKind::Holding) => Ok(()),
            Some(k) => table.invalid(
                "heartbeat.kind",
                format!("{:?}", k.as_str()),
                "the heartbeat is written: it must be a holding register",
            ),
        }
    }

    /// Both limits must be representable in u's raw type (after the inverse scaling).
    fn validate_raw_limits(&self, table: &Table) -> Result<(), ConfigError> {
        for (name, v) in [("u_min", self.u_min), ("u_max", self.u_max)] {
            let raw = self.u.to_raw(v);
            let (lo, hi) = self.u.data_type.raw_range();
            if !(lo..=hi).contains(&raw.round()) {
                return table.invalid(
                    name,
                    v,
                    &format!(
                        "is raw {raw} in u's register, outside the {} range [{lo}, {hi}]",
                        self.u.data_type.as_str()
                    ),
                );
            }
        }
        Ok(())
    }

    /// No two signals may share a register of the same table.
    fn validate_no_overlap(&self, table: &Table) -> Result<(), ConfigError> {
        let mut spans = vec![
            ("y", self.y.kind, self.y.registers()),
            ("u", self.u.kind, self.u.registers()),
        ];
        if let Some(h) = self.heartbeat {
            let hb = u32::from(h.address);
            spans.push(("heartbeat", h.kind, hb..hb + 1));
        }
        for i in 0..spans.len() {
            for j in i + 1..spans.len() {
                let (na, ka, ra) = &spans[i];
                let (nb, kb, rb) = &spans[j];
                if ka == kb && ra.start < rb.end && rb.start < ra.end {
                    return table.invalid(
                        &format!("{nb}.address"),
                        rb.start,
                        &format!(
                            "{nb} (registers {}..={}) overlaps {na} (registers {}..={}) in the {} table",
                            rb.start,
                            rb.end - 1,
                            ra.start,
                            ra.end - 1,
                            ka.as_str()
                        ),
                    );
                }
            }
        }
        Ok(())
    }
}

impl SignalSpec {
    /// Check one analog signal (`y` or `u`) at dotted path `at`: a register kind of 16-bit
    /// words, registers within the address space, a finite non-zero scale (engineering
    /// units per raw unit), a finite offset (engineering units), and a word order only
    /// where there are two words.
    pub fn validate(&self, origin: &str, at: &str) -> Result<(), ConfigError> {
        let table = Table { origin, at };
        if matches!(self.kind, RegisterKind::Coil | RegisterKind::DiscreteInput) {
            return table.invalid(
                "kind",
                format!("{:?}", self.kind.as_str()),
                "a coil or discrete input holds one bit; an analog signal needs `input` or `holding` registers",
            );
        }
        if self.registers().end > 1 << 16 {
            return table.invalid(
                "address",
                self.address,
                &format!(
                    "a {} needs {} registers: the last one would be past 65535",
                    self.data_type.as_str(),
                    self.data_type.words()
                ),
            );
        }
        if !(self.scale.is_finite() && self.scale != 0.0) {
            return table.invalid(
                "scale",
                self.scale,
                "must be finite and non-zero (the command write divides by it)",
            );
        }
        if !self.offset.is_finite() {
            return table.invalid("offset", self.offset, "must be finite");
        }
        if self.data_type.words() == 1 && self.word_order != WordOrder::Big {
            return table.invalid(
                "word_order",
                "\"little\"",
                &format!(
                    "a {} has one register: word order applies to 32-bit types",
                    self.data_type.as_str()
                ),
            );
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MAP: &str = r#"
host = "127.0.0.1"
port = 5020
timeout_ms = 20
backoff_initial_ms = 50
backoff_max_ms = 1000
u_min = -2.0
u_max = 8.0
[y]
kind = "input"
address = 0
type = "f32"
[u]
kind = "holding"
address = 0
type = "i16"
scale = 0.001
[heartbeat]
kind = "holding"
address = 10
"#;

    fn with(replace: &str, by: &str) -> Result<ModbusSpec, ConfigError> {
        assert!(MAP.contains(replace), "{replace}");
        ModbusSpec::from_toml_str(&MAP.replacen(replace, by, 1), "map.toml")
    }

    fn refused(replace: &str, by: &str, needles: &[&str]) {
        let e = with(replace, by).unwrap_err().to_string();
        assert!(e.starts_with("map.toml: "), "{e}");
        for n in needles {
            assert!(e.contains(n), "`{n}` not in: {e}");
        }
    }

    #[test]
    fn the_heartbeat_is_optional() {
        let text = "host = \"127.0.0.1\"\nu_min = 0.0\nu_max = 5.0\n\
                    [y]\nkind = \"input\"\naddress = 0\ntype = \"f32\"\n\
                    [u]\nkind = \"holding\"\naddress = 0\ntype = \"f32\"\n";
        let m = ModbusSpec::from_toml_str(text, "map.toml").unwrap();
        assert_eq!(m.heartbeat, None);
    }

    #[test]
    fn a_valid_map_takes_its_defaults() {
        let m = with("", "").unwrap();
        assert_eq!(m.unit_id, 1);
        assert_eq!(m.y.word_order, WordOrder::Big);
        assert_eq!((m.y.scale, m.y.offset), (1.0, 0.0));
        assert_eq!(m.y.registers(), 0..2);
        assert_eq!(m.u.to_raw(1.5), 1500.0);
        assert_eq!(m.u.to_engineering(1500.0), 1.5);
    }

    #[test]
    fn the_link_knobs_take_their_documented_defaults() {
        let mut text = MAP.to_string();
        for line in [
            "port = 5020\n",
            "timeout_ms = 20\n",
            "backoff_initial_ms = 50\n",
            "backoff_max_ms = 1000\n",
        ] {
            assert!(text.contains(line), "{line}");
            text = text.replacen(line, "", 1);
        }
        let m = ModbusSpec::from_toml_str(&text, "map.toml").unwrap();
        assert_eq!((m.port, m.unit_id), (502, 1));
        assert_eq!(
            (m.timeout_ms, m.backoff_initial_ms, m.backoff_max_ms),
            (50.0, 100.0, 5000.0)
        );
        // A first wait longer than the default maximum names the default.
        let e =
            ModbusSpec::from_toml_str(&format!("backoff_initial_ms = 9000\n{text}"), "map.toml")
                .unwrap_err()
                .to_string();
        assert!(
            e.contains("`backoff_max_ms` = 5000") && e.contains("defaults to 5000 ms"),
            "{e}"
        );
    }

    #[test]
    fn malformed_maps_are_refused_naming_field_and_value() {
        refused(
            "address = 10",
            "address = 0",
            &[
                "field `heartbeat.address` = 0",
                "overlaps u (registers 0..=0)",
            ],
        );
        // u (holding 0) and y (input 0) are in different tables: no overlap; but a holding
        // y at 0..=1 overlaps u at 0.
        refused(
            "kind = \"input\"",
            "kind = \"holding\"",
            &["`u.address` = 0", "overlaps y", "holding table"],
        );
        refused(
            "kind = \"input\"",
            "kind = \"coil\"",
            &["`y.kind` = \"coil\"", "one bit"],
        );
        refused(
            "[u]\nkind = \"holding\"",
            "[u]\nkind = \"input\"",
            &["`u.kind` = \"input\"", "holding register"],
        );
        refused(
            "[heartbeat]\nkind = \"holding\"",
            "[heartbeat]\nkind = \"discrete_input\"",
            &["`heartbeat.kind`", "holding"],
        );
        refused(
            "scale = 0.001",
            "scale = 0.0",
            &["`u.scale` = 0", "non-zero"],
        );
        refused("timeout_ms = 20", "timeout_ms = 0", &["`timeout_ms` = 0"]);
        refused(
            "backoff_max_ms = 1000",
            "backoff_max_ms = 1e300",
            &["`backoff_max_ms` = 1000000", "at most 86400000 ms"],
        );
        refused(
            "backoff_max_ms = 1000",
            "backoff_max_ms = 10",
            &["`backoff_max_ms` = 10", ">= backoff_initial_ms = 50"],
        );
        refused(
            "u_min = -2.0",
            "u_min = 9.0",
            &["`u_min` = 9", "< u_max = 8"],
        );
        // i16 at 0.001 per count holds ±32.767: 40 does not fit.
        refused(
            "u_max = 8.0",
            "u_max = 40.0",
            &["`u_max` = 40", "outside the i16 range"],
        );
        refused("port = 5020", "port = 0", &["`port` = 0"]);
        refused(
            "type = \"f32\"",
            "type = \"f64\"",
            &["unknown variant `f64`", "u16", "f32"],
        );
        refused("[u]", "[u]\nwird = 1", &["unknown field `wird`"]);
        refused(
            "address = 0\ntype = \"f32\"",
            "address = 65535\ntype = \"f32\"",
            &["`y.address` = 65535", "past 65535"],
        );
        refused(
            "scale = 0.001",
            "scale = 0.001\nword_order = \"little\"",
            &["`u.word_order`", "32-bit"],
        );
    }

    #[test]
    fn field_names_carry_the_table_path() {
        let mut m = with("", "").unwrap();
        m.u.scale = f64::NAN;
        let e = m
            .validate("sc.toml", "plant.modbus")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("sc.toml: field `plant.modbus.u.scale` = NaN"),
            "{e}"
        );
    }
}
