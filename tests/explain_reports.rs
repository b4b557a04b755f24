//! Issue 14: reports that explain themselves, tested on the data that goes into report.md and
//! the figures. The results come from the committed reports' results.json files (read only),
//! altered where a case needs it (an infeasible baseline, a linear constraint, an old solver
//! spelling), and rendered by `kedopt::report::render` alone.

use kedopt::report::render;
use kedopt::results::{ConstraintRow, OptimiseResults, ParetoResults, SolversResults};

fn read<T: serde::de::DeserializeOwned>(kind: &str) -> T {
    let path = format!("{}/reports/{kind}/results.json", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap()
}

fn file(out: &[(String, Vec<u8>)], name: &str) -> String {
    let (_, b) = out.iter().find(|(n, _)| n == name).unwrap_or_else(|| {
        panic!(
            "no {name} in {:?}",
            out.iter().map(|o| &o.0).collect::<Vec<_>>()
        )
    });
    String::from_utf8_lossy(b).into_owned()
}

fn row(name: &str, kind: &str, upper: f64, base: f64, opt: f64) -> ConstraintRow {
    ConstraintRow {
        name: name.into(),
        kind: kind.into(),
        expression: if kind == "mass" {
            "beams + plates".into()
        } else {
            "link.h - link.w".into()
        },
        unit: if kind == "mass" {
            "kg".into()
        } else {
            "m".into()
        },
        upper,
        strict: false,
        baseline_value: base,
        baseline_slack: upper - base,
        optimum_value: opt,
        optimum_slack: upper - opt,
    }
}

/// An optimise result whose baseline breaks the cap and a linear constraint.
fn infeasible_optimise() -> OptimiseResults {
    let mut r: OptimiseResults = read("optimise");
    r.mass_max_kg = 20.0;
    r.constraints = vec![
        row("total mass", "mass", 20.0, 22.318, 20.0),
        row("square links", "linear", 0.0, 0.007, -0.002),
    ];
    r.baseline_violations = vec![
        "total mass 22.318 kg is over the cap of 20.000 kg (by 2.318 kg)".into(),
        "`square links`: link.h - link.w = 0.007000 m is above its bound 0 m (by 0.007000 m)"
            .into(),
    ];
    r
}

/// Item 2: every constraint with its value and slack at baseline and optimum, in report.md
/// and results.json.
#[test]
fn item2_every_constraint_is_reported_with_value_and_slack() {
    let r = infeasible_optimise();
    let out = render::optimise(&r).unwrap();
    let md = file(&out, "report.md");
    assert!(md.contains("## Constraints"), "{md}");
    assert!(
        md.contains("total mass (mass)") && md.contains("square links (linear)"),
        "{md}"
    );
    assert!(md.contains("slack at the baseline"), "{md}");
    assert!(
        md.contains("-2.318 **broken**"),
        "the baseline's broken cap: {md}"
    );
    assert!(
        md.contains("0.000 (active)"),
        "the optimum's active cap: {md}"
    );
    assert!(
        md.contains("`square links`: link.h - link.w <= 0"),
        "in the problem statement: {md}"
    );
    let json: serde_json::Value = serde_json::from_str(&file(&out, "results.json")).unwrap();
    assert_eq!(json["constraints"][1]["name"], "square links");
    assert!((json["constraints"][1]["baseline_slack"].as_f64().unwrap() + 0.007).abs() < 1e-12);
    assert_eq!(json["baseline_violations"].as_array().unwrap().len(), 2);
}

/// Item 2: an infeasible baseline is marked everywhere it appears: the text, the comparison
/// table's column ("+29 %" is measured from it) and the reference line of the convergence
/// plot.
#[test]
fn item2_an_infeasible_baseline_is_marked_everywhere() {
    let out = render::optimise(&infeasible_optimise()).unwrap();
    let md = file(&out, "report.md");
    assert!(
        md.contains("**The study design is infeasible for this problem**"),
        "{md}"
    );
    assert!(
        md.contains("- total mass 22.318 kg is over the cap"),
        "{md}"
    );
    assert!(
        md.contains("baseline (study design (infeasible))"),
        "comparison header: {md}"
    );
    let conv = file(&out, "convergence.svg");
    assert!(
        conv.contains("study design (infeasible)"),
        "the reference line's legend"
    );
    // A feasible baseline is not marked.
    let ok: OptimiseResults = read("optimise");
    let out = render::optimise(&ok).unwrap();
    assert!(!file(&out, "report.md").contains("infeasible"));
    assert!(!file(&out, "convergence.svg").contains("infeasible"));
}

/// Item 5: one spelling of solver names (kebab-case, also for results.json files written
/// with `trust_region`) and the status in words.
#[test]
fn item5_solver_names_are_kebab_case_and_status_is_in_words() {
    let mut r: OptimiseResults = read("optimise");
    r.solver = "trust_region".into();
    r.status = kedopt::optim::Status::BudgetExhausted;
    let out = render::optimise(&r).unwrap();
    let md = file(&out, "report.md");
    assert!(
        md.contains("Solver `trust-region`: **evaluation budget used up**"),
        "{md}"
    );
    assert!(
        !md.contains("trust_region") && !md.contains("BudgetExhausted"),
        "{md}"
    );
    assert!(file(&out, "convergence.svg").contains("trust-region"));
    assert!(!file(&out, "convergence.svg").contains("trust_region"));
    let mut s: SolversResults = read("solvers");
    for x in s.runs.iter_mut() {
        x.solver = x.solver.replace('-', "_");
    }
    for x in s.summary.iter_mut() {
        x.solver = x.solver.replace('-', "_");
    }
    let out = render::solvers(&s).unwrap();
    let md = file(&out, "report.md");
    assert!(
        !md.contains("trust_region") && !md.contains("tr_unstructured"),
        "{md}"
    );
    assert!(
        !md.contains("Converged") && !md.contains("BudgetExhausted"),
        "{md}"
    );
    assert!(!file(&out, "convergence.svg").contains("trust_region"));
    let mut p: ParetoResults = read("pareto");
    p.solver = "trust_region".into();
    let md = file(&render::pareto(&p).unwrap(), "report.md");
    assert!(
        md.contains("(`trust-region`)") && !md.contains("Converged |"),
        "{md}"
    );
}

/// Item 10: the run summary is said once, the variables at a bound are listed, the mode
/// shapes are embedded.
#[test]
fn item10_optimise_report_says_its_summary_once_and_lists_bounds_and_shapes() {
    let mut r: OptimiseResults = read("optimise");
    r.message = "1 run(s); 281 iterations; 0 QP failures".into();
    let md = file(&render::optimise(&r).unwrap(), "report.md");
    assert_eq!(md.matches("iterations").count(), 1, "{md}");
    assert!(!md.contains("QP failures"), "{md}");
    assert!(md.contains("## Variables at a bound"), "{md}");
    assert!(md.contains("`l_ab` = 117.25 mm (its lower bound)"), "{md}");
    assert!(
        md.contains("![optimum mode shapes](optimum_mode_shapes.png)"),
        "{md}"
    );
    let mut p: ParetoResults = read("pareto");
    let (k, v) = p.front[0]
        .design
        .iter()
        .next()
        .map(|(k, v)| (k.clone(), *v))
        .unwrap();
    p.variables = vec![kedopt::results::VariableRow {
        name: k.clone(),
        lower: v,
        upper: 2.0 * v,
        start: v,
        optimum: v,
    }];
    let md = file(&render::pareto(&p).unwrap(), "report.md");
    assert!(
        md.contains("| at a bound |"),
        "a column of the front table: {md}"
    );
    assert!(
        md.contains(&format!(
            "1 of 1 free variables of the chosen optimum ended at a bound: `{k}`"
        )),
        "{md}"
    );
}

/// Item 11: each design's map on its own colour scale plus a ratio map; the Pareto legend
/// says the grey dots include designs over their cap; the study sha256 whole.
#[test]
fn item11_maps_ratio_pareto_legend_and_whole_sha() {
    let r: OptimiseResults = read("optimise");
    let out = render::optimise(&r).unwrap();
    for f in [
        "ratio_map_f1.png",
        "ratio_map_f1-f4.png",
        "baseline_map_f1.png",
        "optimum_map_f1.png",
    ] {
        assert!(out.iter().any(|(n, _)| n == f), "{f}");
    }
    let md = file(&out, "report.md");
    assert!(
        md.contains(&format!("`{}`", r.provenance.study_sha256)),
        "whole sha256: {md}"
    );
    // Own colour scales: the baseline's f1 bar ends near the baseline's own maximum, far
    // below the optimum's.
    let ratio = render::ratio_map(&r.optimum.map, &r.baseline.map);
    let f = |m: &kedopt::results::MapData, i: usize| m.points[i].frequencies_hz[0];
    for i in 0..ratio.points.len() {
        let want = f(&r.optimum.map, i) / f(&r.baseline.map, i);
        assert!((f(&ratio, i) - want).abs() < 1e-12);
    }
    let b = render::map_range_of(&[&r.baseline.map], 0..1).unwrap();
    let o = render::map_range_of(&[&r.optimum.map], 0..1).unwrap();
    assert!(
        b.1 < o.0,
        "the two designs' f1 ranges do not overlap: {b:?} {o:?}"
    );

    let mut p: ParetoResults = read("pareto");
    p.cloud_over_cap = Some(7);
    let svg = file(&render::pareto(&p).unwrap(), "pareto.svg");
    assert!(
        svg.contains("7 infeasible in their run: over its cap or colliding"),
        "legend"
    );
    // An older results.json does not count them: the legend still says some are over.
    p.cloud_over_cap = None;
    let svg = file(&render::pareto(&p).unwrap(), "pareto.svg");
    assert!(
        svg.contains("some infeasible in their run"),
        "legend of an old results.json"
    );
}

/// Item 11: the mode-shape figure's data: each component named at its place, the scale
/// stated in the row title, the undeformed frame drawn beside the deformed one.
#[test]
fn item11_mode_shapes_name_components_and_state_their_scale() {
    use kedopt::kinematics::Pose;
    let study = kedopt::study::Study::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/studies/paper.toml"
    )))
    .unwrap();
    let r = kedopt::analysis::pose_modes(study.design(), Pose::HOME, 1, 4).unwrap();
    let s = kedopt::run::shapes::mode_segments(
        &r.mechanism.frame,
        &r.assembled.reduction,
        &r.eigen.vectors[0],
        0.12,
        "Mode 1".into(),
    );
    let names: Vec<&str> = s.labels.iter().map(|l| l.1.as_str()).collect();
    for n in ["A (yoke)", "B (ring)", "platform", "link 1", "link 4"] {
        assert!(names.contains(&n), "{n} in {names:?}");
    }
    let platform = s.labels.iter().find(|l| l.1 == "platform").unwrap().0;
    let a = s.labels.iter().find(|l| l.1 == "A (yoke)").unwrap().0;
    assert!(
        platform[2] > 0.1 && a[2] < 0.0,
        "platform above, A below: {platform:?} {a:?}"
    );
    assert_eq!(s.undeformed.len(), s.deformed.len());
    assert!(s.undeformed != s.deformed);
    let title = render::shape_title(&s);
    assert!(
        title.contains(&format!("mass-normalised mode x {:.3}", s.scale)),
        "{title}"
    );
}

/// Item 11: the maps say where the tilt is in degrees (axis label and the worst pose).
#[test]
fn item11_maps_show_tilt_in_degrees() {
    let r: OptimiseResults = read("optimise");
    let h = render::map_heatmap(&r.baseline.map, 0, "t", None);
    assert!(h.x_label.contains("0.5 is 30 deg"), "{}", h.x_label);
    let worst = r.baseline.map.worst().unwrap();
    let want = format!("{:.1} deg tilt", render::tilt_deg(worst.wx, worst.wy));
    assert!(
        h.markers[0].label.contains(&want),
        "{:?}",
        h.markers[0].label
    );
    assert!((render::tilt_deg(0.0, 0.5) - 30.0).abs() < 1e-9);
}

/// Issue 13: the optimum's f1 map shows where the frequency that holds lies. Rendered from the
/// committed reports/optimise/results.json (refined: n >= 2 poses added, the last at the
/// workspace minimum): the added poses are marked `+1` .. `+n`, the workspace minimum shares
/// the last one's marker, and the report says what the markers are. Without refinement, the
/// workspace minimum gets a marker of its own.
#[test]
fn f1_maps_mark_the_workspace_minimum_and_the_added_poses() {
    let r: OptimiseResults = read("optimise");
    let rf = r
        .refinement
        .as_ref()
        .expect("the optimise study refines its poses");
    let n = rf.added_poses.len();
    assert!(n >= 2, "{n} poses added");
    let out = render::optimise(&r).unwrap();
    let svg = file(&out, "optimum_map_f1.svg");
    let cert = r.optimum.certified.as_ref().unwrap();
    let minimum = format!("workspace minimum: {:.2} Hz", cert.certified_hz);
    let labels: Vec<&str> = svg
        .split("<text")
        .skip(1)
        .filter_map(|t| t.split('>').nth(1))
        .map(|t| t.split('<').next().unwrap_or("").trim())
        .collect();
    // every added pose is labelled; the minimum is labelled once, sharing the label of the
    // added pose it lies on when it lies on one (an accepted round's minimum is a pose the set
    // already has, not necessarily the last one added)
    for k in 1..=n {
        let own = format!("+{k}");
        let shared = format!("+{k}, {minimum}");
        assert!(
            labels.contains(&own.as_str()) || labels.contains(&shared.as_str()),
            "no +{k} label: {labels:?}"
        );
    }
    let with_min = labels.iter().filter(|l| l.ends_with(&minimum)).count();
    assert_eq!(with_min, 1, "the minimum's label: {labels:?}");
    assert!(file(&out, "report.md").contains("are the poses that pose refinement added"));
    let base = file(&out, "baseline_map_f1.svg");
    let bc = r.baseline.certified.as_ref().unwrap();
    assert!(base.contains(&format!("workspace minimum: {:.2} Hz", bc.certified_hz)));
    assert!(!base.contains("\n+1\n"));
}

/// Issue 20 item 2: an edited design is not called Table 1. The committed paper and Pareto
/// results rendered once as they are (Table 1) and once with `design_is_table1 = false`: the
/// paper report then names the study file's design, does not blame the Table 2 gap on the
/// reconstruction, and neither report calls its design "Table 1 design".
#[test]
fn an_edited_design_is_named_the_study_design() {
    use kedopt::results::PaperResults;
    let mut paper: PaperResults = read("paper");
    let table1 = file(&render::paper(&paper).unwrap(), "report.md");
    assert!(table1.contains("Design: the paper's Table 1."), "{table1}");
    assert!(table1.contains("reconstruction"));
    paper.provenance.design_is_table1 = false;
    paper.provenance.study_file = "studies/edited.toml".into();
    let edited = file(&render::paper(&paper).unwrap(), "report.md");
    assert!(
        edited.contains("Design: the study's own (`[design]` of `studies/edited.toml`)"),
        "{edited}"
    );
    assert!(
        !edited.contains(
            "the reconstruction \
         is stiffer"
        ),
        "{edited}"
    );
    assert!(
        !edited
            .replace("of the Table 1 design;", "")
            .contains("Table 1 design"),
        "{edited}"
    );
    let mut pareto: ParetoResults = read("pareto");
    pareto.provenance.design_is_table1 = false;
    pareto.provenance.study_file = "studies/other.toml".into();
    let md = file(&render::pareto(&pareto).unwrap(), "report.md");
    assert!(!md.contains("Table 1 design"), "{md}");
    assert!(
        md.contains("Red star: the study design (the `[design]` in `studies/other.toml`)"),
        "{md}"
    );
    assert!(
        md.contains("were not: over the cap or colliding: the solver probes"),
        "{md}"
    );
}

/// Issue 20 item 5: one F per role, named, and one gain. The optimise and Pareto reports and
/// the CLI headlines quote the gain in certified F (the least f1 over the continuous
/// workspace), computed here from the results' own certified minima; the comparison table
/// names its grid F and its certified F apart.
#[test]
fn one_gain_in_certified_f_everywhere() {
    use kedopt::report::explain::{headline_optimise, headline_pareto};
    let r: OptimiseResults = read("optimise");
    let (oc, bc) = (
        r.optimum.certified.as_ref().unwrap().certified_hz,
        r.baseline.certified.as_ref().unwrap().certified_hz,
    );
    let gain = format!("{:+.1} %", 100.0 * (oc / bc - 1.0));
    let md = file(&render::optimise(&r).unwrap(), "report.md");
    let head = md
        .lines()
        .find(|l| l.contains("**Certified F**"))
        .unwrap_or_else(|| panic!("no certified headline:\n{md}"));
    assert!(
        head.contains(&format!("{oc:.3} Hz")) && head.contains(&gain),
        "{head}"
    );
    let table: Vec<&str> = md
        .lines()
        .filter(|l| l.starts_with("| grid F") || l.starts_with("| **certified F**"))
        .collect();
    assert_eq!(table.len(), 2, "{md}");
    assert!(table[1].contains(&format!("**{gain}**")), "{}", table[1]);
    let cli = headline_optimise(&r);
    assert!(
        cli.contains(&gain) && cli.contains(&format!("{oc:.3}")),
        "{cli}"
    );
    // the grid-based gain is nowhere called the gain
    let grid_gain = format!(
        "{:+.1} %",
        100.0 * (r.objective_hz / r.baseline.objective_hz - 1.0)
    );
    if grid_gain != gain {
        assert!(!cli.contains(&grid_gain), "{cli}");
        assert!(!head.contains(&grid_gain), "{head}");
    }

    let p: ParetoResults = read("pareto");
    let (oc, bc) = (
        p.chosen.certified.as_ref().unwrap().certified_hz,
        p.baseline.certified.as_ref().unwrap().certified_hz,
    );
    let gain = format!("{:+.1} %", 100.0 * (oc / bc - 1.0));
    let md = file(&render::pareto(&p).unwrap(), "report.md");
    let line = md
        .lines()
        .find(|l| l.contains("the front reaches"))
        .unwrap();
    assert!(
        line.contains(&format!("**{gain}**")) && line.contains(&format!("{oc:.3}")),
        "{line}"
    );
    assert!(
        headline_pareto(&p).contains(&gain),
        "{}",
        headline_pareto(&p)
    );
}

/// Issue 20 item 6: `ratio_map_f1` on its own colour scale (the four modes' made its range one
/// flat colour), the f1..f4 panels on one shared scale, and no panel's x label carrying the
/// long tilt note that ran into the next panel and under the colour bar.
#[test]
fn ratio_maps_scale_and_labels() {
    let r: OptimiseResults = read("optimise");
    let ratio = render::ratio_map(&r.optimum.map, &r.baseline.map);
    let (single, panels) = render::ratio_heatmaps(&ratio, "Optimum / study design");
    let single = single.unwrap();
    assert_eq!(single.range, None);
    assert_eq!(panels.len(), 4);
    let shared = panels[0].range.unwrap();
    assert!(panels.iter().all(|p| p.range == Some(shared)));
    let f1 = ratio.points.iter().map(|p| p.frequencies_hz[0]);
    let (lo, hi) = f1.fold((f64::INFINITY, f64::NEG_INFINITY), |a, v| {
        (a.0.min(v), a.1.max(v))
    });
    // f1's own range is a small part of the shared one
    assert!(
        (hi - lo) < 0.5 * (shared.1 - shared.0),
        "{lo}..{hi} in {shared:?}"
    );
    for p in &panels {
        assert!(
            !p.x_label.contains("tilt") && p.x_label.len() < 40,
            "{}",
            p.x_label
        );
    }
}

/// Issue 20 item 15: mode shapes carry each member's section (so a view draws it as deep as it
/// is) and state the scale physically. Closed form from Table 1 (MODEL.md): link 1's lower
/// segment (the 16th beam: 7 of A, 8 of B before it) runs along z, its 19 mm width along y and
/// its 26 mm height along x, so its half-extents are (13, 9.5, 0) mm; the largest displacement
/// is drawn as 12 % of the frame's size, and the row title says so.
#[test]
fn mode_shapes_carry_sections_and_a_physical_scale() {
    use kedopt::exec::Executor;
    use kedopt::run::design::modal_summary;
    use kedopt::study::Study;
    let study =
        Study::load(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/paper.toml"))
            .unwrap();
    let s = modal_summary(study.design(), &study, 4, &Executor::sequential()).unwrap();
    let shape = &s.shapes[0];
    assert_eq!(shape.half_extents.len(), shape.undeformed.len());
    let h = shape.half_extents[15];
    for (got, want) in h.iter().zip([0.013, 0.0095, 0.0]) {
        assert!((got - want).abs() < 1e-12, "{h:?}");
    }
    // the sub-plates' lines (after the beams) have no section
    assert_eq!(*shape.half_extents.last().unwrap(), [0.0; 3]);
    assert_eq!(shape.fraction, 0.12);
    let title = render::shape_title(shape);
    assert!(
        title.contains("largest displacement drawn as 12 % of the frame's size"),
        "{title}"
    );
}

/// Issue 20 item 13: the report's design table is in millimetres (results.json stays SI): the
/// optimum's `link.h` row shows its SI value times 1000.
#[test]
fn design_table_in_millimetres() {
    let r: OptimiseResults = read("optimise");
    let md = file(&render::optimise(&r).unwrap(), "report.md");
    let row = md
        .lines()
        .find(|l| l.starts_with("| `link.h` [mm]"))
        .unwrap_or_else(|| panic!("no link.h row in mm:\n{md}"));
    let v = r.optimum.design["link.h"];
    assert!(row.contains(&format!("| {:.2} |", v * 1e3)), "{row} vs {v}");
    assert!(!md.contains("` [m] |"), "a design row still in m");
}
