//! The bad-study corpus: every file in tests/bad_studies/ must be rejected with a diagnostic
//! that names the key, the line and the column, and says what is wrong.

use std::path::Path;

use kedopt::study::Study;

/// (file stem, key, line, column, substrings of the message).
const CASES: &[(&str, &str, usize, usize, &[&str])] = &[
    (
        "array_for_table",
        "design.a_arm",
        6,
        1,
        &["invalid type: array", "section table"],
    ),
    (
        "bad_kind",
        "study.kind",
        3,
        8,
        &["unknown variant `papr`", "did you mean `paper`?"],
    ),
    (
        "bad_workspace_type",
        "workspace.type",
        6,
        8,
        &["unknown variant `sphere`", "`cone` or `box`"],
    ),
    (
        "beam_unknown",
        "model.beam",
        6,
        8,
        &["unknown variant `timoshenco`", "did you mean `timoshenko`?"],
    ),
    (
        "bounds_unknown_key",
        "optimise.variables.r1.uper",
        8,
        22,
        &["unknown field `uper`", "did you mean `upper`?"],
    ),
    (
        "box_reversed",
        "workspace.theta1_deg",
        7,
        1,
        &["theta1_deg = [20.0, -20.0]", "increasing range"],
    ),
    (
        "box_singular",
        "workspace.theta2_deg",
        8,
        1,
        &["theta2_deg = [-90.0, 90.0]", "singular pose", "85 deg"],
    ),
    (
        "crlf_unicode",
        "solvers.solvers[1]",
        11,
        27,
        &["`bfgs` is not a solver"],
    ),
    (
        "crossbar_too_wide",
        "design.a_cross.w",
        7,
        13,
        &[
            "impossible geometry",
            "crossbar",
            "does not fit inside B's ring",
        ],
    ),
    (
        "design_outside_bounds",
        "optimise.variables.r1",
        11,
        1,
        &["design.r1", "0.06 is outside the bounds [0.065, 0.08]"],
    ),
    (
        "design_r3",
        "design.r3",
        7,
        1,
        &["unknown field `r3`", "`r1`, `r2`"],
    ),
    (
        "desing_table",
        "desing",
        5,
        2,
        &["unknown field `desing`", "did you mean `design`?"],
    ),
    (
        "dotted_design_key",
        "design.a_arm.d",
        7,
        7,
        &["unknown field `d`", "expected `w` or `h`"],
    ),
    ("duplicate_key", "design.r1", 8, 1, &["duplicate key `r1`"]),
    (
        "empty",
        "study",
        1,
        1,
        &["missing the [study] table", "`name` and `kind`"],
    ),
    (
        "grid_0",
        "workspace.grid",
        6,
        1,
        &["grid = 0", "out of range (1 to 101)"],
    ),
    (
        "grid_1000",
        "workspace.grid",
        6,
        1,
        &["grid = 1000", "out of range (1 to 101)"],
    ),
    (
        "grid_float",
        "workspace.grid",
        6,
        8,
        &["floating point `9.0`", "expected an integer"],
    ),
    (
        "inertia_two",
        "design.plate2.inertia",
        6,
        35,
        &["invalid length 2", "array of length 3"],
    ),
    (
        "invalid_utf8",
        "design",
        6,
        6,
        &["not UTF-8", "0xe9", "offset 51"],
    ),
    (
        "linear_unknown_variable",
        "optimise.linear[1].terms.r9",
        17,
        21,
        &["linear[1] (`typo`)", "`r9` is not a design variable"],
    ),
    (
        "link_collides",
        "design.link.w",
        6,
        10,
        &[
            "impossible geometry",
            "links 1/3 collide with B's short sides",
            "0.0375 m > c_b = 0.0260 m",
        ],
    ),
    (
        "link_too_short",
        "design.l_ab",
        6,
        1,
        &["l_ab = 0.0500 m is too short", "0.0700 m"],
    ),
    (
        "lower_ge_upper",
        "optimise.variables.r1.lower",
        8,
        8,
        &["lower = 0.07 is not below upper = 0.05"],
    ),
    (
        "mass_cap_infeasible",
        "optimise.mass_max_kg",
        6,
        1,
        &[
            "mass_max_kg = 5 kg",
            "lightest design the bounds allow (21.621 kg)",
            "infeasible",
        ],
    ),
    (
        "material_unknown_key",
        "design.material.E",
        6,
        28,
        &["unknown field `E`", "did you mean `e`?"],
    ),
    ("mesh_0", "model.mesh", 6, 1, &["mesh = 0", "(1 to 32)"]),
    ("mesh_99", "model.mesh", 6, 1, &["mesh = 99", "(1 to 32)"]),
    (
        "mesh_convergence_range",
        "paper.mesh_convergence[2]",
        6,
        27,
        &["mesh_convergence[2] = 64", "(1 to 32)"],
    ),
    (
        "refine_mean_objective",
        "optimise.refine_poses",
        8,
        1,
        &["refine_poses needs objective = \"min\""],
    ),
    (
        "refine_rounds_without_refine",
        "optimise.refine_rounds",
        7,
        1,
        &["`refine_rounds` has no effect without refine_poses = true"],
    ),
    (
        "refine_in_pareto",
        "optimise.refine_poses",
        7,
        1,
        &["refine_poses is for optimise studies", "kind = \"pareto\""],
    ),
    (
        "compare_slenderness_same",
        "optimise.compare_slenderness",
        8,
        1,
        &["compare_slenderness = 2 equals min_slenderness"],
    ),
    (
        "min_slenderness_negative",
        "optimise.min_slenderness",
        7,
        1,
        &["min_slenderness = -1 must lie in (0, 100]"],
    ),
    (
        "missing_kind",
        "study.kind",
        1,
        2,
        &["missing key `kind` in `study`"],
    ),
    (
        "missing_mass_cap",
        "optimise.mass_max_kg",
        5,
        2,
        &["missing key `mass_max_kg` in `optimise`"],
    ),
    (
        "missing_name",
        "study.name",
        1,
        2,
        &["missing key `name` in `study`"],
    ),
    (
        "missing_study",
        "study",
        1,
        1,
        &["missing the [study] table"],
    ),
    (
        "missing_upper",
        "optimise.variables.r1.upper",
        8,
        1,
        &["missing key `upper` in `optimise.variables.r1`"],
    ),
    (
        "name_with_slash",
        "study.name",
        2,
        1,
        &["`../elsewhere`", "plain folder name"],
    ),
    (
        "nan_size",
        "design.l_ab",
        6,
        1,
        &["`l_ab` = NaN", "positive size"],
    ),
    (
        "negative_budget",
        "optimise.budget",
        7,
        10,
        &["integer `-5`", "non-negative integer"],
    ),
    (
        "modulus_in_gpa",
        "design.material.e",
        6,
        28,
        &["`e` = 206 Pa", "in GPa? then write 206e9"],
    ),
    (
        "section_in_mm",
        "design.a_arm.w",
        6,
        11,
        &["`a_arm.w` = 14 m", "in millimetres it would be 0.014"],
    ),
    (
        "density_in_g_per_cm3",
        "design.material.rho",
        6,
        14,
        &["`rho` = 7.85 kg/m^3", "in g/cm^3? then write 7850"],
    ),
    (
        "negative_density",
        "design.material.rho",
        6,
        14,
        &["`material.rho` = -7800", "must be positive"],
    ),
    (
        "negative_inertia",
        "design.plate1.inertia",
        6,
        24,
        &["[0.04, -0.04, 0.06]", "must all be positive"],
    ),
    (
        "negative_size",
        "design.r1",
        6,
        1,
        &["`r1` = -0.06", "positive size in metres"],
    ),
    (
        "optimise_missing",
        "study.kind",
        3,
        1,
        &["kind = \"optimise\" needs an [optimise] table"],
    ),
    (
        "optimise_unknown_key",
        "optimise.budjet",
        7,
        1,
        &["unknown field `budjet`", "did you mean `budget`?"],
    ),
    (
        "pareto_caps_1",
        "pareto.caps",
        13,
        1,
        &["caps = 1", "(2 to 100)"],
    ),
    (
        "pareto_min_ge_max",
        "pareto.mass_min_kg",
        11,
        1,
        &["mass range 25 .. 20 kg", "increasing"],
    ),
    (
        "quantile_missing",
        "optimise.objective",
        7,
        1,
        &["objective = \"quantile\" needs `quantile`"],
    ),
    (
        "rect_hh",
        "design.a_arm.hh",
        6,
        22,
        &["unknown field `hh`", "did you mean `h`?"],
    ),
    (
        "shear_coefficient_eb",
        "model.shear_coefficient",
        6,
        1,
        &[
            "only used with beam = \"timoshenko\"",
            "default of a paper study",
        ],
    ),
    (
        "shear_coefficient_zero",
        "model.shear_coefficient",
        7,
        1,
        &["shear_coefficient = 0 must lie in (0, 1]"],
    ),
    (
        "solvers_unknown",
        "solvers.solvers[1]",
        11,
        19,
        &["`genetic` is not a solver", "nelder-mead"],
    ),
    (
        "start_outside",
        "optimise.variables.r1.start",
        8,
        36,
        &["start 0.09 is outside the bounds [0.05, 0.07]"],
    ),
    (
        "string_for_number",
        "design.r1",
        6,
        6,
        &["invalid type: string \"0.06\"", "expected a number"],
    ),
    (
        "study_unknown_key",
        "study.seeds",
        4,
        1,
        &["unknown field `seeds`", "did you mean `seed`?"],
    ),
    (
        "tilt_0",
        "workspace.tilt_max_deg",
        6,
        1,
        &["tilt_max_deg = 0", "above 0"],
    ),
    (
        "tilt_85",
        "workspace.tilt_max_deg",
        7,
        1,
        &["tilt_max_deg = 85", "singular tilt (85 deg"],
    ),
    (
        "tilt_max_typo",
        "workspace.tilt_max",
        7,
        1,
        &["unknown field `tilt_max`", "did you mean `tilt_max_deg`?"],
    ),
    (
        "unclosed_array",
        "workspace.theta1_deg",
        8,
        1,
        &["missing comma between array elements", "starts on line 7"],
    ),
    (
        "unclosed_bracket",
        "design",
        5,
        8,
        &["unclosed table", "expected `]`"],
    ),
    (
        "unknown_solver",
        "optimise.solver",
        7,
        1,
        &["`bfgs` is not a solver", "trust-region"],
    ),
    // Issue 14 item 4: a file that starts with [optimise] is missing [study] first of all.
    (
        "optimise_without_study",
        "study",
        1,
        1,
        &["missing the [study] table"],
    ),
    // Issue 14 item 4: a quoted variable key with a dot is reported at its own line.
    (
        "unknown_quoted_variable",
        "optimise.variables.a_arm.q",
        9,
        1,
        &["`a_arm.q` is not a design variable"],
    ),
    (
        "unknown_variable",
        "optimise.variables.r3",
        9,
        1,
        &["`r3` is not a design variable", "link.h"],
    ),
    (
        "variables_array",
        "optimise.variables",
        7,
        13,
        &["invalid type: array", "expected a table"],
    ),
    (
        "zero_section",
        "design.link.w",
        6,
        10,
        &["`link.w` = 0", "positive size"],
    ),
];

fn load(name: &str) -> String {
    let path = format!("tests/bad_studies/{name}.toml");
    let err = match Study::load(&path) {
        Ok(_) => panic!("{path} was accepted"),
        Err(e) => e,
    };
    let text = err.to_string();
    assert!(
        err.diagnostics()
            .iter()
            .all(|d| d.file == path && d.line >= 1 && d.column >= 1),
        "{text}"
    );
    text
}

#[test]
fn every_bad_study_names_key_line_and_column() {
    let mut failures = Vec::new();
    for &(name, key, line, column, subs) in CASES {
        let path = format!("tests/bad_studies/{name}.toml");
        let err = match Study::load(&path) {
            Ok(_) => {
                failures.push(format!("{name}: accepted"));
                continue;
            }
            Err(e) => e,
        };
        let text = err.to_string();
        let hit = err.diagnostics().iter().find(|d| d.key == key);
        let Some(d) = hit else {
            failures.push(format!("{name}: no diagnostic for key `{key}`:\n{text}"));
            continue;
        };
        if (d.line, d.column) != (line, column) {
            failures.push(format!(
                "{name}: `{key}` at {}:{}, expected {line}:{column}:\n{text}",
                d.line, d.column
            ));
        }
        for s in subs {
            if !d.message.contains(s) {
                failures.push(format!("{name}: message lacks {s:?}:\n{text}"));
            }
        }
        let loc = format!("{path}:{line}:{column}");
        if !text.contains(&loc) || !text.contains(&format!("key `{key}`")) {
            failures.push(format!("{name}: display lacks `{loc}` or the key:\n{text}"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}

#[test]
fn corpus_and_table_agree() {
    let mut files: Vec<String> = std::fs::read_dir("tests/bad_studies")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    files.sort();
    let mut names: Vec<String> = CASES.iter().map(|c| c.0.to_string()).collect();
    names.sort();
    assert_eq!(
        files, names,
        "every corpus file needs a row in CASES and vice versa"
    );
    assert!(CASES.len() >= 24);
    for name in &files {
        load(name);
    }
}

#[test]
fn caret_underlines_the_key_in_the_source_line() {
    let text = load("rect_hh");
    assert!(
        text.contains("6 | a_arm = { w = 0.014, hh = 0.070 }")
            && text.contains("  |                      ^^ key `design.a_arm.hh`"),
        "{text}"
    );
}

#[test]
fn integers_are_accepted_where_floats_are_expected() {
    let src = "[study]\nname = \"ok\"\nkind = \"paper\"\n[design]\nl_ab = 1\n[workspace]\ntilt_max_deg = 30\n";
    let s = Study::from_source("ok.toml", src).unwrap();
    assert_eq!(s.file.workspace.tilt_max_deg, 30.0);
    assert_eq!(s.file.design.l_ab, 1.0);
    let src = "[study]\nname = \"ok\"\nkind = \"paper\"\n[workspace]\ntype = \"box\"\ntheta1_deg = [-20, 20]\ntheta2_deg = [0, 10]\ngrid = 3\n";
    let s = Study::from_source("ok.toml", src).unwrap();
    assert_eq!(s.samples.len(), 9);
}

#[test]
fn the_shipped_studies_are_valid() {
    for entry in std::fs::read_dir("studies").unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_some_and(|e| e == "toml") {
            Study::load(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        }
    }
    assert!(Path::new("studies/paper.toml").exists());
}
