//! `hil paper`: the paper's reproducible tables and figures, regenerated from the project's
//! own code.
//!
//! [`tables`] computes (pure, no I/O), [`render`] writes Markdown and a self-contained HTML
//! page, [`printed`] holds the paper's printed values. The scenarios are the repository's
//! own (`scenarios/fig*.toml`), compiled into the binary, so the command runs anywhere.

pub mod printed;
pub mod render;
pub mod tables;

/// A scenario shipped with the repository, by file name (compiled in).
pub fn shipped_scenario(name: &str) -> Option<&'static str> {
    Some(match name {
        "fig3.toml" => include_str!("../../../scenarios/fig3.toml"),
        "fig3-gpc.toml" => include_str!("../../../scenarios/fig3-gpc.toml"),
        "fig4.toml" => include_str!("../../../scenarios/fig4.toml"),
        "fig4-gpc.toml" => include_str!("../../../scenarios/fig4-gpc.toml"),
        "fig5.toml" => include_str!("../../../scenarios/fig5.toml"),
        "fig5-gpc.toml" => include_str!("../../../scenarios/fig5-gpc.toml"),
        "fig9-gmv.toml" => include_str!("../../../scenarios/fig9-gmv.toml"),
        _ => return None,
    })
}
