//! The controller crate's integration tests: design, identification, limits, runtime and
//! the model file's property tests, one test binary.

mod analysis;
mod design;
mod design_extremes;
mod design_props;
mod ident;
mod limits;
mod model_file_props;
mod runtime;
