//! The values the paper prints, in one place (Tables 2, 3 and 4 of *Unrestricted Horizon
//! Predictive Control applied to a nonlinear SISO system*).

/// Table 3: (law, Ny, λ, printed M_T, printed M_S); GPC with Nu = Ny and C = 1.
pub const TABLE_3: [(&str, usize, f64, f64, f64); 6] = [
    ("gpc", 6, 4.0, 1.0364, 0.8039),
    ("uhpc", 6, 4.0, 1.0295, 0.7928),
    ("gpc", 18, 10.0, 1.0000, 0.6667),
    ("uhpc", 18, 10.0, 1.0055, 0.7192),
    ("gpc", 12, 7.0, 1.0073, 0.6928),
    ("uhpc", 12, 7.0, 1.0236, 0.7417),
];

/// Table 4: (law, printed runtime of one iteration in s, printed parameter count), MATLAB
/// 2019b on an i5-8250U.
pub const TABLE_4: [(&str, f64, usize); 4] = [
    ("uhpc", 6.30e-6, 27),
    ("gpc", 5.10e-6, 24),
    ("gmv", 6.20e-6, 10),
    ("pid", 4.10e-6, 8),
];

/// Table 2 rows in order: ISE, IAE, ISU, TVC, σ²_Δu, σ²_u, σ²_y, σ²_φ.
pub const TABLE_2_ROWS: [&str; 8] = ["ISE", "IAE", "ISU", "TVC", "σ²_Δu", "σ²_u", "σ²_y", "σ²_φ"];

/// Table 2, GPC column (Fig 5: noise of variance 0.005 on y).
pub const TABLE_2_GPC: [f64; 8] = [
    2.5386e2, 2.4513e2, 1.6141e3, 1.6224e3, 2.1741, 1.1301, 1.9952, 1.0399e2,
];

/// Table 2, UHPC column.
pub const TABLE_2_UHPC: [f64; 8] = [
    1.8721e2, 2.0734e2, 6.4999e2, 1.0158e3, 8.2690e-1, 4.5500e-1, 1.9696, 3.9386e1,
];

/// Section 5: the identified CSTR model, A(q⁻¹) (q⁰ first).
pub const IDENT_A: [f64; 3] = [1.0, -1.8419, 0.8422];

/// Section 5: B(q⁻¹), acting on q⁻¹u (d = 1).
pub const IDENT_B: [f64; 2] = [0.0900, -0.0888];

/// Section 5: C(q⁻¹).
pub const IDENT_C: [f64; 3] = [1.0, -0.0681, -0.0401];

/// Section 5: R² (eq 38) of the identified model on its validation data.
pub const IDENT_R2: f64 = 0.9886;
