//! `modelDescription.xml` of FMI 2.0 and FMI 3.0, read into one shape: what the plant and
//! `hil fmu inspect` need (identity, co-simulation capabilities, variables, the default
//! experiment). Pure: text in, [`ModelDescription`] out.
//!
//! FMI 2.0 declares each variable as `<ScalarVariable name valueReference causality
//! variability initial><Real start unit/></ScalarVariable>`; FMI 3.0 names the type in the
//! element (`<Float64 name valueReference causality variability start unit/>`). Both become a
//! [`Variable`] with a [`VarType`] of the FMI 2.0 vocabulary (Real, Integer, Boolean,
//! String, Enumeration) plus the FMI 3.0 type name it came from.

use serde::Serialize;

/// The FMI version of an FMU.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum FmiVersion {
    /// FMI 2.0.x (`fmiVersion="2.0"`).
    #[serde(rename = "2.0")]
    V2,
    /// FMI 3.0.x (`fmiVersion="3.0"` or later 3.x).
    #[serde(rename = "3.0")]
    V3,
}

impl FmiVersion {
    /// The platform directory of this host's shared libraries under `binaries/`.
    pub fn platform_dir(self) -> &'static str {
        match self {
            FmiVersion::V2 => "linux64",
            FmiVersion::V3 => "x86_64-linux",
        }
    }

    /// "2.0" or "3.0".
    pub fn as_str(self) -> &'static str {
        match self {
            FmiVersion::V2 => "2.0",
            FmiVersion::V3 => "3.0",
        }
    }
}

/// The kind of value a variable holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum VarType {
    /// A floating-point number (FMI 2 Real; FMI 3 Float64 or Float32).
    Real,
    /// An integer (FMI 2 Integer; FMI 3 Int8..Int64, UInt8..UInt64).
    Integer,
    /// A boolean.
    Boolean,
    /// A string.
    String,
    /// An enumeration (an integer with named items).
    Enumeration,
    /// Something else (FMI 3 Binary or Clock): listed, never read or written by the plant.
    Other,
}

/// A variable's causality.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "camelCase")]
pub enum Causality {
    /// A parameter, set before initialisation.
    Parameter,
    /// A parameter computed from others.
    CalculatedParameter,
    /// An input the importer sets.
    Input,
    /// An output the importer reads.
    Output,
    /// A local variable (may be readable).
    Local,
    /// The independent variable (time).
    Independent,
    /// FMI 3: a structural parameter.
    StructuralParameter,
}

impl Causality {
    fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "parameter" => Self::Parameter,
            "calculatedParameter" => Self::CalculatedParameter,
            "input" => Self::Input,
            "output" => Self::Output,
            "local" => Self::Local,
            "independent" => Self::Independent,
            "structuralParameter" => Self::StructuralParameter,
            _ => return None,
        })
    }

    /// The name as written in `modelDescription.xml`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Parameter => "parameter",
            Self::CalculatedParameter => "calculatedParameter",
            Self::Input => "input",
            Self::Output => "output",
            Self::Local => "local",
            Self::Independent => "independent",
            Self::StructuralParameter => "structuralParameter",
        }
    }
}

/// One variable of the model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Variable {
    /// Its unique name.
    pub name: String,
    /// Value reference, the handle the FMI functions take.
    pub value_reference: u32,
    /// Causality.
    pub causality: Causality,
    /// Variability as written (`constant`, `fixed`, `tunable`, `discrete`, `continuous`).
    pub variability: String,
    /// The kind of value.
    #[serde(rename = "type")]
    pub var_type: VarType,
    /// The element name it was declared with (`Real`, `Float64`, `Int32`, ...).
    pub declared_as: String,
    /// Unit, if declared.
    pub unit: Option<String>,
    /// Start value as written, if declared.
    pub start: Option<String>,
    /// Description, if any.
    pub description: Option<String>,
}

/// The co-simulation interface of the FMU.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CoSimulation {
    /// Model identifier: the shared library's file stem and (FMI 2) the functions' prefix.
    pub model_identifier: String,
    /// Whether the FMU takes communication steps of varying size.
    pub can_handle_variable_step_size: bool,
    /// Whether the FMU can save and restore its state.
    pub can_get_and_set_state: bool,
}

/// `<DefaultExperiment>`, seconds.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct DefaultExperiment {
    /// Start time.
    pub start_time: Option<f64>,
    /// Stop time.
    pub stop_time: Option<f64>,
    /// Relative tolerance.
    pub tolerance: Option<f64>,
    /// Step size.
    pub step_size: Option<f64>,
}

/// What `modelDescription.xml` says.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelDescription {
    /// FMI version.
    pub fmi_version: FmiVersion,
    /// `fmiVersion` as written.
    pub fmi_version_text: String,
    /// Model name.
    pub model_name: String,
    /// FMI 2 `guid`, FMI 3 `instantiationToken`.
    pub guid: String,
    /// Generating tool, if named.
    pub generation_tool: Option<String>,
    /// Description, if any.
    pub description: Option<String>,
    /// The co-simulation interface, if the FMU has one.
    pub co_simulation: Option<CoSimulation>,
    /// Whether the FMU has a model-exchange interface.
    pub model_exchange: bool,
    /// Every variable, in file order.
    pub variables: Vec<Variable>,
    /// The default experiment.
    pub default_experiment: DefaultExperiment,
}

/// Why `modelDescription.xml` cannot be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DescriptionError {
    /// Not well-formed XML.
    #[error("modelDescription.xml is not well-formed XML: {0}")]
    Xml(String),
    /// A required element or attribute is missing or malformed.
    #[error("modelDescription.xml: {0}")]
    Schema(String),
}

fn schema<T>(msg: impl Into<String>) -> Result<T, DescriptionError> {
    Err(DescriptionError::Schema(msg.into()))
}

fn flag(node: roxmltree::Node<'_, '_>, name: &str) -> bool {
    node.attribute(name) == Some("true")
}

fn opt_f64(node: roxmltree::Node<'_, '_>, name: &str) -> Result<Option<f64>, DescriptionError> {
    match node.attribute(name) {
        None => Ok(None),
        Some(v) => v.trim().parse().map(Some).or_else(|_| {
            schema(format!(
                "<{}> attribute {name} = {v:?} is not a number",
                node.tag_name().name()
            ))
        }),
    }
}

impl ModelDescription {
    /// Parse the text of `modelDescription.xml`.
    pub fn parse(text: &str) -> Result<Self, DescriptionError> {
        let doc = roxmltree::Document::parse_with_options(
            text,
            roxmltree::ParsingOptions {
                allow_dtd: false,
                ..Default::default()
            },
        )
        .map_err(|e| DescriptionError::Xml(e.to_string()))?;
        let root = doc.root_element();
        if root.tag_name().name() != "fmiModelDescription" {
            return schema(format!(
                "the root element is <{}>, not <fmiModelDescription>",
                root.tag_name().name()
            ));
        }
        let Some(version_text) = root.attribute("fmiVersion") else {
            return schema("<fmiModelDescription> has no fmiVersion attribute");
        };
        let fmi_version = if version_text.starts_with("2.") {
            FmiVersion::V2
        } else if version_text.starts_with("3.") {
            FmiVersion::V3
        } else {
            return schema(format!(
                "fmiVersion = {version_text:?}: the stack loads FMI 2.0 and 3.0 FMUs"
            ));
        };
        let token_attr = match fmi_version {
            FmiVersion::V2 => "guid",
            FmiVersion::V3 => "instantiationToken",
        };
        let Some(guid) = root.attribute(token_attr) else {
            return schema(format!(
                "<fmiModelDescription> has no {token_attr} attribute"
            ));
        };
        let Some(model_name) = root.attribute("modelName") else {
            return schema("<fmiModelDescription> has no modelName attribute");
        };
        let child = |name: &str| root.children().find(|c| c.has_tag_name(name));
        let co_simulation = match child("CoSimulation") {
            None => None,
            Some(cs) => {
                let Some(id) = cs.attribute("modelIdentifier") else {
                    return schema("<CoSimulation> has no modelIdentifier attribute");
                };
                if id.is_empty() || id.contains(['/', '\\', '\0']) || id.starts_with('.') {
                    return schema(format!(
                        "<CoSimulation> modelIdentifier = {id:?} is not a file name"
                    ));
                }
                Some(CoSimulation {
                    model_identifier: id.to_string(),
                    can_handle_variable_step_size: flag(
                        cs,
                        "canHandleVariableCommunicationStepSize",
                    ),
                    can_get_and_set_state: flag(cs, "canGetAndSetFMUstate")
                        || flag(cs, "canGetAndSetFMUState"),
                })
            }
        };
        let default_experiment = match child("DefaultExperiment") {
            None => DefaultExperiment::default(),
            Some(d) => DefaultExperiment {
                start_time: opt_f64(d, "startTime")?,
                stop_time: opt_f64(d, "stopTime")?,
                tolerance: opt_f64(d, "tolerance")?,
                step_size: opt_f64(d, "stepSize")?,
            },
        };
        let variables = match child("ModelVariables") {
            None => Vec::new(),
            Some(mv) => match fmi_version {
                FmiVersion::V2 => variables_v2(mv)?,
                FmiVersion::V3 => variables_v3(mv)?,
            },
        };
        let mut seen = std::collections::BTreeSet::new();
        for v in &variables {
            if !seen.insert(v.name.as_str()) {
                return schema(format!("variable {:?} is declared twice", v.name));
            }
        }
        Ok(Self {
            fmi_version,
            fmi_version_text: version_text.to_string(),
            model_name: model_name.to_string(),
            guid: guid.to_string(),
            generation_tool: root.attribute("generationTool").map(str::to_string),
            description: root.attribute("description").map(str::to_string),
            co_simulation,
            model_exchange: child("ModelExchange").is_some(),
            variables,
            default_experiment,
        })
    }

    /// The variable called `name`.
    pub fn variable(&self, name: &str) -> Option<&Variable> {
        self.variables.iter().find(|v| v.name == name)
    }

    /// Up to three variable names closest to `name` that `keep` accepts, best first.
    pub fn close_matches(&self, name: &str, keep: impl Fn(&Variable) -> bool) -> Vec<&str> {
        let mut scored: Vec<(f64, &str)> = self
            .variables
            .iter()
            .filter(|v| keep(v))
            .map(|v| (strsim::jaro_winkler(name, &v.name), v.name.as_str()))
            .collect();
        scored.sort_by(|a, b| b.0.total_cmp(&a.0));
        scored.into_iter().take(3).map(|(_, n)| n).collect()
    }
}

fn causality_of(node: roxmltree::Node<'_, '_>, name: &str) -> Result<Causality, DescriptionError> {
    match node.attribute("causality") {
        None => Ok(Causality::Local),
        Some(c) => Causality::parse(c).map_or_else(
            || schema(format!("variable {name:?}: unknown causality {c:?}")),
            Ok,
        ),
    }
}

fn value_reference(node: roxmltree::Node<'_, '_>, name: &str) -> Result<u32, DescriptionError> {
    match node
        .attribute("valueReference")
        .map(|v| v.trim().parse::<u32>())
    {
        Some(Ok(vr)) => Ok(vr),
        Some(Err(_)) | None => schema(format!(
            "variable {name:?} has no valueReference that is a 32-bit unsigned integer"
        )),
    }
}

fn variables_v2(mv: roxmltree::Node<'_, '_>) -> Result<Vec<Variable>, DescriptionError> {
    let mut out = Vec::new();
    for sv in mv.children().filter(|c| c.has_tag_name("ScalarVariable")) {
        let Some(name) = sv.attribute("name") else {
            return schema("a <ScalarVariable> has no name");
        };
        let Some(ty) = sv.children().find(|c| c.is_element()) else {
            return schema(format!("variable {name:?} declares no type element"));
        };
        let declared = ty.tag_name().name();
        let var_type = match declared {
            "Real" => VarType::Real,
            "Integer" => VarType::Integer,
            "Boolean" => VarType::Boolean,
            "String" => VarType::String,
            "Enumeration" => VarType::Enumeration,
            other => return schema(format!("variable {name:?} has unknown type <{other}>")),
        };
        out.push(Variable {
            name: name.to_string(),
            value_reference: value_reference(sv, name)?,
            causality: causality_of(sv, name)?,
            variability: sv
                .attribute("variability")
                .unwrap_or("continuous")
                .to_string(),
            var_type,
            declared_as: declared.to_string(),
            unit: ty.attribute("unit").map(str::to_string),
            start: ty.attribute("start").map(str::to_string),
            description: sv.attribute("description").map(str::to_string),
        });
    }
    Ok(out)
}

fn variables_v3(mv: roxmltree::Node<'_, '_>) -> Result<Vec<Variable>, DescriptionError> {
    let mut out = Vec::new();
    for v in mv.children().filter(|c| c.is_element()) {
        let declared = v.tag_name().name();
        let Some(name) = v.attribute("name") else {
            return schema(format!("a <{declared}> variable has no name"));
        };
        let var_type = match declared {
            "Float64" | "Float32" => VarType::Real,
            "Int8" | "UInt8" | "Int16" | "UInt16" | "Int32" | "UInt32" | "Int64" | "UInt64" => {
                VarType::Integer
            }
            "Boolean" => VarType::Boolean,
            "String" => VarType::String,
            "Enumeration" => VarType::Enumeration,
            "Binary" | "Clock" => VarType::Other,
            other => return schema(format!("variable {name:?} has unknown type <{other}>")),
        };
        let start = match v.attribute("start") {
            Some(s) => Some(s.to_string()),
            // FMI 3 strings carry their start as <Start value=".."/>.
            None => v
                .children()
                .find(|c| c.has_tag_name("Start"))
                .and_then(|s| s.attribute("value"))
                .map(str::to_string),
        };
        let default_variability = if var_type == VarType::Real {
            "continuous"
        } else {
            "discrete"
        };
        out.push(Variable {
            name: name.to_string(),
            value_reference: value_reference(v, name)?,
            causality: causality_of(v, name)?,
            variability: v
                .attribute("variability")
                .unwrap_or(default_variability)
                .to_string(),
            var_type,
            declared_as: declared.to_string(),
            unit: v.attribute("unit").map(str::to_string),
            start,
            description: v.attribute("description").map(str::to_string),
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    const V2: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="tank" guid="{abc}" generationTool="t 1.0">
  <CoSimulation modelIdentifier="tank" canHandleVariableCommunicationStepSize="true"/>
  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.1"/>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="0" causality="input"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="1" causality="output" initial="exact"><Real start="1" unit="m"/></ScalarVariable>
    <ScalarVariable name="n" valueReference="2" causality="parameter" variability="fixed"><Integer start="3"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="2"/></Outputs></ModelStructure>
</fmiModelDescription>"#;

    const V3: &str = r#"<fmiModelDescription fmiVersion="3.0" modelName="m" instantiationToken="{t}">
  <CoSimulation modelIdentifier="m" canGetAndSetFMUState="true"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent"/>
    <Float64 name="u" valueReference="1" causality="input" start="0"/>
    <Float64 name="y" valueReference="2" causality="output" unit="K"/>
    <Int32 name="n" valueReference="3" causality="parameter" variability="fixed" start="2"/>
    <String name="s" valueReference="4" causality="parameter" variability="fixed"><Start value="hi"/></String>
  </ModelVariables>
</fmiModelDescription>"#;

    #[test]
    fn fmi2_variables_and_capabilities_are_read() {
        let d = ModelDescription::parse(V2).unwrap();
        assert_eq!(d.fmi_version, FmiVersion::V2);
        assert_eq!((d.model_name.as_str(), d.guid.as_str()), ("tank", "{abc}"));
        assert_eq!(d.generation_tool.as_deref(), Some("t 1.0"));
        let cs = d.co_simulation.as_ref().unwrap();
        assert!(cs.can_handle_variable_step_size && !cs.can_get_and_set_state);
        assert!(!d.model_exchange);
        let y = d.variable("y").unwrap();
        assert_eq!(
            (y.value_reference, y.causality, y.var_type),
            (1, Causality::Output, VarType::Real)
        );
        assert_eq!(
            (y.unit.as_deref(), y.start.as_deref()),
            (Some("m"), Some("1"))
        );
        assert_eq!(d.variable("n").unwrap().var_type, VarType::Integer);
        assert_eq!(d.default_experiment.step_size, Some(0.1));
    }

    #[test]
    fn fmi3_variables_take_their_type_from_the_element() {
        let d = ModelDescription::parse(V3).unwrap();
        assert_eq!(d.fmi_version, FmiVersion::V3);
        assert_eq!(d.guid, "{t}");
        assert!(d.co_simulation.as_ref().unwrap().can_get_and_set_state);
        assert_eq!(
            d.variable("time").unwrap().causality,
            Causality::Independent
        );
        let n = d.variable("n").unwrap();
        assert_eq!(
            (n.var_type, n.declared_as.as_str()),
            (VarType::Integer, "Int32")
        );
        assert_eq!(d.variable("s").unwrap().start.as_deref(), Some("hi"));
        assert_eq!(d.variable("y").unwrap().variability, "continuous");
    }

    #[test]
    fn malformed_descriptions_are_named() {
        let e = ModelDescription::parse("<fmiModelDescription").unwrap_err();
        assert!(matches!(e, DescriptionError::Xml(_)), "{e}");
        let e = ModelDescription::parse("<other/>").unwrap_err().to_string();
        assert!(e.contains("<other>"), "{e}");
        let e = ModelDescription::parse(
            r#"<fmiModelDescription fmiVersion="1.0" modelName="m" guid="g"/>"#,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("\"1.0\"") && e.contains("2.0 and 3.0"), "{e}");
        let e =
            ModelDescription::parse(&V2.replace("valueReference=\"1\"", "valueReference=\"x\""))
                .unwrap_err()
                .to_string();
        assert!(e.contains("\"y\"") && e.contains("valueReference"), "{e}");
        let e = ModelDescription::parse(&V2.replace("name=\"n\"", "name=\"u\""))
            .unwrap_err()
            .to_string();
        assert!(e.contains("declared twice"), "{e}");
    }

    #[test]
    fn close_matches_rank_similar_names() {
        let d = ModelDescription::parse(V2).unwrap();
        assert_eq!(
            d.close_matches("yy", |v| v.causality == Causality::Output),
            vec!["y"]
        );
    }
}
