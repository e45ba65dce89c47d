//! `hil paper`: the paper's reproducible tables and figures, regenerated from the project's
//! own code.
//!
//! [`tables`], [`curves`] and [`ident`] compute (pure, no I/O), [`plot`] draws figures of
//! named curves, [`render`] writes the figures, Markdown and a self-contained HTML page,
//! [`printed`] holds the paper's printed values. The scenarios are the repository's
//! own (`scenarios/fig*.toml`), compiled into the binary, so the command runs anywhere.

pub mod curves;
pub mod ident;
pub mod plot;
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
        "fig7.toml" => include_str!("../../../scenarios/fig7.toml"),
        "fig8.toml" => include_str!("../../../scenarios/fig8.toml"),
        "fig9.toml" => include_str!("../../../scenarios/fig9.toml"),
        "fig9-gmv.toml" => include_str!("../../../scenarios/fig9-gmv.toml"),
        "fig10.toml" => include_str!("../../../scenarios/fig10.toml"),
        "fig10-gpc.toml" => include_str!("../../../scenarios/fig10-gpc.toml"),
        "fig11.toml" => include_str!("../../../scenarios/fig11.toml"),
        "fig11-gpc.toml" => include_str!("../../../scenarios/fig11-gpc.toml"),
        "identify.toml" => include_str!("../../../scenarios/identify.toml"),
        _ => return None,
    })
}
