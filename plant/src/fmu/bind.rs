//! The scenario's `[plant.fmu]` table checked against the FMU's model description: the
//! FMI version and interface, this host's binary, and every variable the table names.
//! Pure apart from reading the archive; nothing of the FMU's code runs here, so `hil run`
//! can refuse a bad mapping before any process starts.

use std::path::PathBuf;

use hil_common::scenario::{FmuSpec, FmuValue};

use super::archive::{self, ArchiveError, Unpacked};
use super::description::{Causality, ModelDescription, VarType, Variable};
use super::slave::Value;

/// Why an FMU cannot be the scenario's plant.
#[derive(Debug, thiserror::Error)]
pub enum BindError {
    /// The archive was refused.
    #[error(transparent)]
    Archive(#[from] ArchiveError),
    /// The FMU has no co-simulation interface.
    #[error(
        "{path}: the FMU has no co-simulation interface{}: the plant steps the FMU with DoStep and needs a co-simulation FMU (export it with \"Co-Simulation\" selected)",
        if *model_exchange { " (it is a model-exchange FMU)" } else { "" }
    )]
    NotCoSimulation {
        /// The archive.
        path: String,
        /// Whether it has a model-exchange interface instead.
        model_exchange: bool,
    },
    /// No shared library for this platform.
    #[error(
        "{path}: no binary for this platform: expected binaries/{wanted}/{id}.so; the FMU has {}",
        if platforms.is_empty() { "no binaries/ directory at all".to_string() } else { format!("binaries for {}", platforms.join(", ")) }
    )]
    NoBinary {
        /// The archive.
        path: String,
        /// The platform directory looked for.
        wanted: &'static str,
        /// The model identifier.
        id: String,
        /// What it has.
        platforms: Vec<String>,
    },
    /// A field of `[plant.fmu]` does not fit the FMU.
    #[error("{path}: field `plant.fmu.{field}` = {value}: {reason}")]
    Mapping {
        /// The archive.
        path: String,
        /// The field, below `plant.fmu`.
        field: String,
        /// The value as written.
        value: String,
        /// What is wrong.
        reason: String,
    },
}

/// A variable the plant reads or writes: its reference and type.
#[derive(Debug, Clone, PartialEq)]
pub struct Var {
    /// Its name.
    pub name: String,
    /// Its value reference.
    pub vr: u32,
    /// Its type.
    pub ty: VarType,
}

/// The table's names resolved to value references, and the values to set.
#[derive(Debug, Clone)]
pub struct Binding {
    /// The actuator input u.
    pub input: Var,
    /// The measured output y.
    pub output: Var,
    /// Further outputs to record.
    pub record: Vec<Var>,
    /// Parameters and start values, in the table's order (parameters first).
    pub settings: Vec<(Var, Value)>,
    /// The model identifier (the library's stem).
    pub model_identifier: String,
    /// The library for this host.
    pub library: PathBuf,
}

fn var(v: &Variable) -> Var {
    Var {
        name: v.name.clone(),
        vr: v.value_reference,
        ty: v.var_type,
    }
}

fn suggestions(d: &ModelDescription, name: &str, keep: impl Fn(&Variable) -> bool) -> String {
    let near = d.close_matches(name, keep);
    if near.is_empty() {
        String::new()
    } else {
        format!(
            " (did you mean {}?)",
            near.iter()
                .map(|n| format!("`{n}`"))
                .collect::<Vec<_>>()
                .join(", ")
        )
    }
}

/// The value of `v` for a variable of type `ty`, if they fit.
fn value_for(ty: VarType, v: &FmuValue) -> Option<Value> {
    Some(match (ty, v) {
        (VarType::Real, FmuValue::Real(x)) => Value::Real(*x),
        (VarType::Real, FmuValue::Int(i)) => Value::Real(*i as f64),
        (VarType::Integer | VarType::Enumeration, FmuValue::Int(i)) => {
            Value::Integer(i32::try_from(*i).ok()?)
        }
        (VarType::Boolean, FmuValue::Bool(b)) => Value::Boolean(*b),
        (VarType::String, FmuValue::Str(s)) => Value::Str(s.clone()),
        _ => return None,
    })
}

fn type_name(ty: VarType) -> &'static str {
    match ty {
        VarType::Real => "a Real",
        VarType::Integer => "an Integer",
        VarType::Boolean => "a Boolean",
        VarType::String => "a String",
        VarType::Enumeration => "an Enumeration",
        VarType::Other => "a Binary or Clock",
    }
}

/// Unpack `spec.file` and bind the table to it.
pub fn open(spec: &FmuSpec) -> Result<(Unpacked, Binding), BindError> {
    let fmu = archive::unpack(&spec.file)?;
    let binding = bind(&fmu, spec)?;
    Ok((fmu, binding))
}

/// Bind the table to an unpacked FMU.
pub fn bind(fmu: &Unpacked, spec: &FmuSpec) -> Result<Binding, BindError> {
    let path = fmu.source.display().to_string();
    let d = &fmu.description;
    let Some(cs) = &d.co_simulation else {
        return Err(BindError::NotCoSimulation {
            path,
            model_exchange: d.model_exchange,
        });
    };
    let Some(library) = fmu.binary(&cs.model_identifier) else {
        return Err(BindError::NoBinary {
            path,
            wanted: d.fmi_version.platform_dir(),
            id: cs.model_identifier.clone(),
            platforms: fmu.platforms.clone(),
        });
    };
    let mapping = |field: &str, value: &str, reason: String| BindError::Mapping {
        path: path.clone(),
        field: field.to_string(),
        value: format!("{value:?}"),
        reason,
    };
    // u and y: a Real (Float64) input and output.
    let io = |field: &str, name: &str, causality: Causality| -> Result<Var, BindError> {
        let is_real = |v: &Variable| v.var_type == VarType::Real;
        let of_kind = |v: &Variable| v.causality == causality && is_real(v);
        let Some(v) = d.variable(name) else {
            return Err(mapping(
                field,
                name,
                format!(
                    "the FMU has no variable of that name{}",
                    suggestions(d, name, of_kind)
                ),
            ));
        };
        if v.causality != causality {
            return Err(mapping(
                field,
                name,
                format!(
                    "is a variable of causality `{}`, not `{}`{}",
                    v.causality.as_str(),
                    causality.as_str(),
                    suggestions(d, name, of_kind)
                ),
            ));
        }
        if !is_real(v) || v.declared_as == "Float32" {
            return Err(mapping(
                field,
                name,
                format!(
                    "is {} variable (declared {}), not a Real / Float64{}",
                    type_name(v.var_type),
                    v.declared_as,
                    suggestions(d, name, of_kind)
                ),
            ));
        }
        Ok(var(v))
    };
    let input = io("input", &spec.input, Causality::Input)?;
    let output = io("output", &spec.output, Causality::Output)?;
    let mut record = Vec::new();
    for (i, name) in spec.record.iter().enumerate() {
        let field = format!("record[{i}]");
        let readable = |v: &Variable| {
            v.var_type == VarType::Real
                && v.declared_as != "Float32"
                && v.causality != Causality::Input
        };
        match d.variable(name) {
            None => {
                return Err(mapping(
                    &field,
                    name,
                    format!(
                        "the FMU has no variable of that name{}",
                        suggestions(d, name, readable)
                    ),
                ));
            }
            Some(v) if !readable(v) => {
                return Err(mapping(
                    &field,
                    name,
                    format!(
                        "is {} {} (declared {}): only Real / Float64 variables other than inputs are recorded",
                        type_name(v.var_type),
                        v.causality.as_str(),
                        v.declared_as
                    ),
                ));
            }
            Some(v) => record.push(var(v)),
        }
    }
    let mut settings = Vec::new();
    for (table, map) in [("parameters", &spec.parameters), ("start", &spec.start)] {
        for (name, value) in map {
            let field = format!("{table}.{name}");
            let is_param = |v: &Variable| {
                matches!(
                    v.causality,
                    Causality::Parameter | Causality::StructuralParameter
                )
            };
            let Some(v) = d.variable(name) else {
                let keep: &dyn Fn(&Variable) -> bool = if table == "parameters" {
                    &is_param
                } else {
                    &|v: &Variable| !is_param(v)
                };
                return Err(mapping(
                    &field,
                    &value.to_string(),
                    format!(
                        "the FMU has no variable `{name}`{}",
                        suggestions(d, name, keep)
                    ),
                ));
            };
            if table == "parameters" && !is_param(v) {
                return Err(mapping(
                    &field,
                    &value.to_string(),
                    format!(
                        "`{name}` is not a parameter (its causality is `{}`): set it in plant.fmu.start",
                        v.causality.as_str()
                    ),
                ));
            }
            if table == "start" && is_param(v) {
                return Err(mapping(
                    &field,
                    &value.to_string(),
                    format!("`{name}` is a parameter: set it in plant.fmu.parameters"),
                ));
            }
            if v.variability == "constant"
                || matches!(
                    v.causality,
                    Causality::Independent | Causality::CalculatedParameter
                )
            {
                return Err(mapping(
                    &field,
                    &value.to_string(),
                    format!(
                        "`{name}` cannot be set (causality `{}`, variability `{}`)",
                        v.causality.as_str(),
                        v.variability
                    ),
                ));
            }
            let v3_narrow = d.fmi_version == super::description::FmiVersion::V3
                && !matches!(
                    v.declared_as.as_str(),
                    "Float64" | "Int32" | "Boolean" | "String"
                );
            let Some(val) = value_for(v.var_type, value).filter(|_| !v3_narrow) else {
                return Err(mapping(
                    &field,
                    &value.to_string(),
                    format!(
                        "`{name}` is {} variable (declared {}); the plant sets Real/Float64, Integer/Int32, Boolean and String variables from numbers, integers, booleans and strings",
                        type_name(v.var_type),
                        v.declared_as
                    ),
                ));
            };
            settings.push((var(v), val));
        }
    }
    Ok(Binding {
        input,
        output,
        record,
        settings,
        model_identifier: cs.model_identifier.clone(),
        library,
    })
}
