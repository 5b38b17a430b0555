//! The numbers the paper prints (SPEC section 7), the reproduction targets.

/// Table 2, RMSE per joint: proposed PPC, Bechlioulis's PPC, proposed DOB, Chen's DOB.
pub const TABLE2: [(&str, &str, [f64; 2]); 4] = [
    (
        "proposed_ppc",
        "Proposed PPC (tracking, rad)",
        [0.008992, 0.071109],
    ),
    (
        "bechlioulis_ppc",
        "Bechlioulis's PPC (tracking, rad)",
        [0.052262, 0.13875],
    ),
    (
        "proposed_dob",
        "Proposed DOB (estimation, N m)",
        [0.030268, 0.032637],
    ),
    (
        "chen_dob",
        "Chen's DOB (estimation, N m)",
        [0.102193, 0.038853],
    ),
];

/// Table 3 factors (gain x 1.0, 1.1, 1.25, 1.5, 2.0).
pub const TABLE3_FACTORS: [f64; 5] = [1.0, 1.1, 1.25, 1.5, 2.0];

/// Table 3, joint-1 RMSE per gain and factor; `None` = "System instability".
pub const TABLE3: [(&str, &str, [Option<f64>; 5]); 4] = [
    (
        "k11",
        "table3_k11",
        [Some(0.008992), Some(0.010542), Some(0.011263), None, None],
    ),
    (
        "k21",
        "table3_k21",
        [
            Some(0.008992),
            Some(0.010846),
            Some(0.013394),
            Some(0.013675),
            Some(0.013368),
        ],
    ),
    (
        "k12",
        "table3_k12",
        [
            Some(0.008992),
            Some(0.013124),
            Some(0.013097),
            Some(0.012446),
            Some(0.010172),
        ],
    ),
    (
        "k22",
        "table3_k22",
        [
            Some(0.008992),
            Some(0.012238),
            Some(0.014691),
            Some(0.010984),
            Some(0.013757),
        ],
    ),
];

/// The sampling study: with lambda_inf = 0.1, periods >= 0.008 s go unstable.
pub const SAMPLING_UNSTABLE_FROM: f64 = 0.008;

/// Differences smaller than this (relative) are not discussed.
pub const TOLERANCE: f64 = 0.10;
