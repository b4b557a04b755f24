use std::collections::HashSet;

use super::*;

fn decode(fig: &Figure) -> image::RgbImage {
    image::load_from_memory_with_format(&fig.png, image::ImageFormat::Png)
        .expect("PNG decodes")
        .to_rgb8()
}

fn distinct_colours(img: &image::RgbImage) -> usize {
    img.pixels().map(|p| p.0).collect::<HashSet<_>>().len()
}

/// PNG has the expected size and is not blank; SVG is a document with the title.
fn check(fig: &Figure, size: (u32, u32), title: &str) {
    let img = decode(fig);
    assert_eq!(img.dimensions(), size);
    assert!(distinct_colours(&img) > 2, "PNG looks blank");
    assert!(fig.svg.starts_with("<svg"), "SVG header");
    assert!(fig.svg.trim_end().ends_with("</svg>"), "SVG closed");
    assert!(fig.svg.contains(title), "SVG contains title {title:?}");
    // PNG text was rasterised: the title strip has dark pixels.
    let dark = (0..img.width())
        .flat_map(|x| (0..40).map(move |y| (x, y)))
        .filter(|&(x, y)| img.get_pixel(x, y).0.iter().all(|&c| c < 100))
        .count();
    assert!(
        dark > 20 || title.is_empty(),
        "title text rasterised in PNG"
    );
}

fn disk_map(n: usize, title: &str) -> Heatmap {
    let c: Vec<f64> = (0..n).map(|i| -0.5 + (i as f64 + 0.5) / n as f64).collect();
    let mut values = Vec::new();
    for &y in &c {
        for &x in &c {
            let r2: f64 = x * x + y * y;
            values.push((r2 <= 0.2).then_some(90.0 + 40.0 * r2 + 5.0 * x));
        }
    }
    Heatmap {
        title: title.into(),
        x_label: "w_x [-]".into(),
        y_label: "w_y [-]".into(),
        colour_label: "f1 [Hz]".into(),
        xs: c.clone(),
        ys: c,
        values,
        range: None,
        markers: vec![Marker::new(0.0, 0.0, "worst pose")],
        polar: None,
    }
}

#[test]
fn heatmap_renders() {
    let fig = heatmap(&disk_map(15, "f1 map")).unwrap();
    check(&fig, (900, 650), "f1 map");
    assert!(fig.svg.contains("f1 [Hz]"));
    assert!(fig.svg.contains("outside workspace"));
}

#[test]
fn heatmap_degenerate() {
    // Empty grid.
    let empty = Heatmap {
        title: "empty map".into(),
        ..Default::default()
    };
    check(&heatmap(&empty).unwrap(), (900, 650), "empty map");
    // All outside.
    let mut m = disk_map(5, "all none");
    m.values.iter_mut().for_each(|v| *v = None);
    check(&heatmap(&m).unwrap(), (900, 650), "all none");
    // NaN / inf values and a NaN marker.
    let mut m = disk_map(6, "nan map");
    m.values[3] = Some(f64::NAN);
    m.values[4] = Some(f64::INFINITY);
    m.markers.push(Marker::new(f64::NAN, 0.0, "bad"));
    let fig = heatmap(&m).unwrap();
    check(&fig, (900, 650), "nan map");
    assert!(fig.svg.contains("no value (NaN)"));
    // Constant field.
    let mut m = disk_map(6, "constant");
    m.values.iter_mut().flatten().for_each(|v| *v = 42.0);
    check(&heatmap(&m).unwrap(), (900, 650), "constant");
    // Single cell.
    let one = Heatmap {
        title: "one cell".into(),
        xs: vec![0.1],
        ys: vec![0.2],
        values: vec![Some(3.0)],
        ..Default::default()
    };
    check(&heatmap(&one).unwrap(), (900, 650), "one cell");
    // Degenerate fixed range and NaN range.
    let mut m = disk_map(6, "zero range");
    m.range = Some((5.0, 5.0));
    check(&heatmap(&m).unwrap(), (900, 650), "zero range");
    m.range = Some((f64::NAN, 1.0));
    check(&heatmap(&m).unwrap(), (900, 650), "zero range");
    // Elongated grid (no equal aspect).
    let long = Heatmap {
        title: "long".into(),
        xs: (0..50).map(|i| i as f64).collect(),
        ys: vec![0.0, 1.0],
        values: (0..100).map(|i| Some(i as f64)).collect(),
        ..Default::default()
    };
    check(&heatmap(&long).unwrap(), (900, 650), "long");
}

#[test]
fn heatmap_shape_mismatch_is_error() {
    let mut m = disk_map(5, "bad");
    m.values.pop();
    assert!(matches!(heatmap(&m), Err(PlotError::ShapeMismatch { .. })));
    assert!(heatmap_grid(&[m], 2, "grid").is_err());
}

#[test]
fn heatmap_grid_renders() {
    let maps: Vec<Heatmap> = (1..=4)
        .map(|i| disk_map(9, &format!("f{i} panel")))
        .collect();
    let fig = heatmap_grid(&maps, 2, "modes over workspace").unwrap();
    check(&fig, (1600, 1250), "modes over workspace");
    assert!(fig.svg.contains("f3 panel"));

    // Shared range: one colour bar on the right.
    let shared: Vec<Heatmap> = maps
        .iter()
        .cloned()
        .map(|mut m| {
            m.range = Some((80.0, 110.0));
            m
        })
        .collect();
    let fig = heatmap_grid(&shared, 2, "shared").unwrap();
    check(&fig, (2 * (800 - 175 + 40) + 175, 1250), "shared");
    assert_eq!(fig.svg.matches("f1 [Hz]").count(), 1);

    // Degenerate: no maps, zero columns, more columns than maps.
    check(
        &heatmap_grid(&[], 2, "nothing").unwrap(),
        (800, 650),
        "nothing",
    );
    check(
        &heatmap_grid(&maps[..1], 0, "zero cols").unwrap(),
        (800, 650),
        "zero cols",
    );
    check(
        &heatmap_grid(&maps[..3], 5, "wide").unwrap(),
        (2400, 650),
        "wide",
    );
}

/// An optimisation's convergence plot: its best-so-far steps and the study design's F as a
/// flat line over the same evaluations.
fn convergence_plot(rise: Vec<(f64, f64)>, f0: f64) -> LinePlot {
    let last = rise.last().map_or(1.0, |p| p.0);
    LinePlot {
        title: "convergence".into(),
        x_label: "model evaluations".into(),
        y_label: "best feasible F [Hz]".into(),
        series: vec![
            series("trust_region", SeriesKind::Step, rise),
            series(
                "study design",
                SeriesKind::Line,
                vec![(1.0, f0), (last, f0)],
            ),
        ],
        log_x: false,
        log_y: false,
    }
}

fn series(name: &str, kind: SeriesKind, points: Vec<(f64, f64)>) -> Series {
    Series {
        name: name.into(),
        points,
        kind,
        colour: None,
    }
}

#[test]
fn line_plot_renders() {
    let pts: Vec<(f64, f64)> = (1..50)
        .map(|i| (i as f64 * 10.0, 80.0 - 20.0 / i as f64))
        .collect();
    let p = LinePlot {
        title: "convergence".into(),
        x_label: "evaluations [-]".into(),
        y_label: "best feasible F [Hz]".into(),
        series: vec![
            series("step", SeriesKind::Step, pts.clone()),
            series(
                "line",
                SeriesKind::Line,
                pts.iter().map(|p| (p.0, p.1 - 3.0)).collect(),
            ),
            series(
                "points",
                SeriesKind::Points,
                pts.iter().map(|p| (p.0, p.1 - 6.0)).collect(),
            ),
            series(
                "both",
                SeriesKind::LineAndPoints,
                pts.iter().map(|p| (p.0, p.1 - 9.0)).collect(),
            ),
        ],
        log_x: false,
        log_y: false,
    };
    let fig = line_plot(&p).unwrap();
    check(&fig, (900, 650), "convergence");
    for name in ["step", "line", "points", "both", "evaluations [-]"] {
        assert!(fig.svg.contains(name), "{name}");
    }
    for (lx, ly) in [(true, false), (false, true), (true, true)] {
        let q = LinePlot {
            log_x: lx,
            log_y: ly,
            ..p.clone()
        };
        check(&line_plot(&q).unwrap(), (900, 650), "convergence");
    }
}

#[test]
fn line_plot_degenerate() {
    let empty = LinePlot {
        title: "no series".into(),
        ..Default::default()
    };
    check(&line_plot(&empty).unwrap(), (900, 650), "no series");
    let cases = [
        vec![],
        vec![(1.0, 2.0)],
        vec![(1.0, 2.0), (1.0, 2.0)],
        vec![
            (f64::NAN, 1.0),
            (2.0, f64::INFINITY),
            (3.0, 4.0),
            (f64::NAN, f64::NAN),
            (5.0, 6.0),
        ],
        vec![(f64::NAN, f64::NAN)],
        vec![(-1.0, -2.0), (0.0, 0.0)],
    ];
    for pts in cases {
        for kind in [
            SeriesKind::Line,
            SeriesKind::Points,
            SeriesKind::LineAndPoints,
            SeriesKind::Step,
        ] {
            for (lx, ly) in [(false, false), (true, true)] {
                let p = LinePlot {
                    title: "degenerate".into(),
                    series: vec![Series {
                        name: String::new(),
                        points: pts.clone(),
                        kind,
                        colour: Some(99),
                    }],
                    log_x: lx,
                    log_y: ly,
                    ..Default::default()
                };
                check(&line_plot(&p).unwrap(), (900, 650), "degenerate");
            }
        }
    }
}

fn pareto_data() -> Pareto {
    let evaluated: Vec<(f64, f64)> = (0..500)
        .map(|i| {
            let m = 8.0 + (i % 50) as f64 * 0.2;
            (m, 40.0 + 4.0 * m - (i / 50) as f64 * 2.0)
        })
        .collect();
    let front: Vec<(f64, f64)> = (0..10)
        .map(|i| (18.0 - i as f64, 40.0 + 4.0 * (18.0 - i as f64)))
        .collect();
    Pareto {
        title: "mass vs frequency".into(),
        evaluated,
        front,
        reference: Some(Marker::new(14.0, 85.93, "Table 1 design")),
        chosen: Some(Marker::new(12.0, 88.0, "")),
        ..Default::default()
    }
}

#[test]
fn pareto_renders() {
    let fig = pareto_plot(&pareto_data()).unwrap();
    check(&fig, (900, 650), "mass vs frequency");
    for s in [
        "Table 1 design",
        "chosen design",
        "Pareto front (10 designs)",
        "total mass [kg]",
        "85.93 Hz",
    ] {
        assert!(fig.svg.contains(s), "{s}");
    }
}

#[test]
fn pareto_degenerate() {
    check(
        &pareto_plot(&Pareto {
            title: "empty pareto".into(),
            ..Default::default()
        })
        .unwrap(),
        (900, 650),
        "empty pareto",
    );
    let p = Pareto {
        title: "one".into(),
        front: vec![(f64::NAN, 1.0), (10.0, 80.0)],
        evaluated: vec![(10.0, 80.0), (f64::INFINITY, 3.0)],
        reference: Some(Marker::new(f64::NAN, 1.0, "nan ref")),
        ..Default::default()
    };
    check(&pareto_plot(&p).unwrap(), (900, 650), "one");
    let p = Pareto {
        title: "ref only".into(),
        reference: Some(Marker::new(10.0, 80.0, "ref")),
        ..Default::default()
    };
    check(&pareto_plot(&p).unwrap(), (900, 650), "ref only");
}

fn frame(amplitude: f64) -> Vec<[[f64; 3]; 2]> {
    let pts: Vec<[f64; 3]> = (0..6)
        .map(|k| {
            let a = k as f64 * std::f64::consts::PI / 3.0;
            [
                0.3 * a.cos() + amplitude * a.sin(),
                0.3 * a.sin(),
                0.2 + amplitude * a.cos(),
            ]
        })
        .collect();
    let mut segs: Vec<[[f64; 3]; 2]> = (0..6).map(|k| [pts[k], pts[(k + 1) % 6]]).collect();
    segs.extend(pts.iter().map(|p| [*p, [0.0, 0.0, 0.0]]));
    segs
}

fn mode(title: &str) -> ModeShape {
    ModeShape {
        title: title.into(),
        undeformed: frame(0.0),
        deformed: frame(0.03),
        points: vec![[0.0, 0.0, 0.0], [0.3, 0.0, 0.2]],
        labels: vec![([0.0, 0.0, 0.0], "component A".into())],
        half_extents: vec![[0.01, 0.02, 0.0]; frame(0.0).len()],
    }
}

#[test]
fn mode_shape_renders() {
    let fig = mode_shape_plot(&mode("Mode 1: 85.93 Hz — sub-plate I about w")).unwrap();
    check(&fig, (1350, 570), "Mode 1: 85.93 Hz — sub-plate I about w");
    for s in ["front view", "side view", "top view", "x [m]", "z [m]"] {
        assert!(fig.svg.contains(s), "{s}");
    }
    let modes: Vec<ModeShape> = (1..=4).map(|i| mode(&format!("Mode {i}"))).collect();
    let fig = mode_shape_grid(&modes, "first four modes").unwrap();
    check(&fig, (1350, 100 + 4 * 500), "first four modes");
    assert!(fig.svg.contains("Mode 4"));
}

#[test]
fn mode_shape_degenerate() {
    check(
        &mode_shape_plot(&ModeShape {
            title: "empty mode".into(),
            ..Default::default()
        })
        .unwrap(),
        (1350, 570),
        "empty mode",
    );
    let m = ModeShape {
        title: "point".into(),
        points: vec![[1.0, 1.0, 1.0]],
        undeformed: vec![[[f64::NAN, 0.0, 0.0], [1.0, 1.0, 1.0]]],
        deformed: vec![[[1.0, 1.0, 1.0], [1.0, 1.0, 1.0]]],
        labels: vec![],
        // a segment seen end-on and one with a NaN end: no band, no panic
        half_extents: vec![[0.1, 0.1, 0.1]],
    };
    check(&mode_shape_plot(&m).unwrap(), (1350, 570), "point");
    // Planar frame (zero extent in y).
    let planar = ModeShape {
        title: "planar".into(),
        undeformed: vec![[[0.0, 0.0, 0.0], [1.0, 0.0, 1.0]]],
        ..Default::default()
    };
    check(&mode_shape_plot(&planar).unwrap(), (1350, 570), "planar");
    check(
        &mode_shape_grid(&[], "no modes").unwrap(),
        (1350, 600),
        "no modes",
    );
}

#[test]
fn helpers() {
    assert_eq!(pad_range(None, 0.1), (0.0, 1.0));
    let (a, b) = pad_range(Some((5.0, 5.0)), 0.1);
    assert!(a < 5.0 && b > 5.0);
    let (a, b) = pad_range(Some((0.0, 0.0)), 0.1);
    assert!(a < 0.0 && b > 0.0);
    assert_eq!(unit_of("total mass [kg]"), Some("kg"));
    assert_eq!(unit_of("w_x [-]"), None);
    assert_eq!(fmt_fixed(-0.0001, 2, 1.0), "0.00");
    assert_eq!(fmt_general(85.934), "85.9");
    assert_eq!(fmt_general(1.0e7), "1e7");
    assert_eq!(tick_decimals(-0.5, 0.5, 7), 1);
    assert_eq!(tick_decimals(0.0, 1.0, 11), 1);
    assert_eq!(viridis(0.0), RGBColor(0x44, 0x01, 0x54));
    assert_eq!(viridis(1.0), RGBColor(0xfd, 0xe7, 0x25));
    assert_eq!(viridis(f64::NAN), viridis(0.0));
    assert!(matches!(
        render(0, 10, &LinePlot::default()),
        Err(PlotError::InvalidSize { .. })
    ));
}

/// Writes the degenerate cases to out/ for a visual check (ignored by default).
#[test]
#[ignore]
fn write_degenerate_examples() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/out");
    std::fs::create_dir_all(dir).unwrap();
    let mut m = disk_map(6, "NaN cells and a constant field");
    m.values.iter_mut().flatten().for_each(|v| *v = 42.0);
    m.values[14] = Some(f64::NAN);
    std::fs::write(
        format!("{dir}/degenerate_heatmap.png"),
        heatmap(&m).unwrap().png,
    )
    .unwrap();
    let p = LinePlot {
        title: "one point, gaps, empty series".into(),
        x_label: "x [mm]".into(),
        y_label: "y [N]".into(),
        series: vec![
            series("single", SeriesKind::Line, vec![(1.0, 2.0)]),
            series(
                "gappy",
                SeriesKind::Line,
                vec![
                    (0.0, 1.0),
                    (1.0, 1.5),
                    (f64::NAN, 0.0),
                    (2.0, 2.5),
                    (3.0, 2.0),
                ],
            ),
            series("empty", SeriesKind::Points, vec![]),
        ],
        ..Default::default()
    };
    std::fs::write(
        format!("{dir}/degenerate_line.png"),
        line_plot(&p).unwrap().png,
    )
    .unwrap();
    let e = LinePlot {
        title: "empty plot".into(),
        x_label: "x".into(),
        y_label: "y".into(),
        ..Default::default()
    };
    std::fs::write(
        format!("{dir}/degenerate_empty_line.png"),
        line_plot(&e).unwrap().png,
    )
    .unwrap();
    let pm = ModeShape {
        title: "empty mode".into(),
        ..Default::default()
    };
    std::fs::write(
        format!("{dir}/degenerate_mode.png"),
        mode_shape_plot(&pm).unwrap().png,
    )
    .unwrap();
}

/// The optimise study's convergence (its 71 improvements over 473 evaluations, to 2
/// decimals; the curve crosses the right part of the upper left on its way up, the study
/// design runs flat along the bottom): the legend, two short labels, fits in the empty
/// top-left corner. A box sized for the widest legend (0.42 of the plot) met the curve there
/// and the picker put the legend lower right, over the flat line (checked against that
/// version).
#[test]
fn legend_box_is_as_wide_as_its_labels() {
    let rise: Vec<(f64, f64)> = vec![
        (1.0, 80.98),
        (4.0, 85.40),
        (36.0, 111.83),
        (41.0, 121.30),
        (44.0, 122.54),
        (48.0, 136.23),
        (53.0, 138.39),
        (55.0, 143.02),
        (64.0, 143.85),
        (66.0, 149.35),
        (82.0, 151.87),
        (84.0, 152.93),
        (87.0, 156.26),
        (92.0, 156.33),
        (108.0, 158.97),
        (109.0, 159.91),
        (117.0, 164.49),
        (118.0, 168.03),
        (123.0, 169.53),
        (124.0, 171.57),
        (126.0, 171.89),
        (142.0, 174.74),
        (143.0, 174.76),
        (144.0, 174.82),
        (147.0, 175.15),
        (150.0, 176.20),
        (156.0, 176.87),
        (168.0, 177.00),
        (179.0, 178.03),
        (181.0, 178.11),
        (182.0, 179.65),
        (193.0, 179.79),
        (200.0, 181.05),
        (206.0, 181.74),
        (219.0, 181.87),
        (234.0, 182.67),
        (235.0, 182.96),
        (238.0, 183.42),
        (247.0, 183.42),
        (256.0, 183.81),
        (325.0, 183.83),
        (336.0, 183.84),
        (341.0, 183.85),
        (346.0, 183.86),
        (347.0, 183.87),
        (348.0, 183.88),
        (354.0, 183.88),
        (373.0, 183.88),
        (380.0, 183.88),
        (387.0, 183.88),
        (389.0, 183.89),
        (394.0, 183.91),
        (403.0, 183.91),
        (404.0, 183.91),
        (407.0, 183.92),
        (408.0, 183.93),
        (409.0, 183.94),
        (410.0, 183.95),
        (411.0, 183.96),
        (417.0, 183.96),
        (418.0, 183.97),
        (419.0, 183.98),
        (420.0, 183.99),
        (421.0, 184.00),
        (422.0, 184.01),
        (423.0, 184.02),
        (424.0, 184.03),
        (432.0, 184.03),
        (439.0, 184.04),
        (443.0, 184.04),
        (473.0, 184.04),
    ];
    let p = convergence_plot(rise, 80.98);
    let (corner, _) = line::legend_corner(&p, Some((1.0, 473.0)), Some((80.98, 184.04)), 790);
    assert!(
        matches!(corner, SeriesLabelPosition::UpperLeft),
        "legend at {corner:?}"
    );
}

/// A run's convergence with the study design as a flat two-point line along the bottom: the
/// legend must go in neither lower corner, where that line runs (it went lower right when
/// each segment was sampled at four points only: checked against that version).
#[test]
fn legend_avoids_a_long_flat_two_point_line() {
    // reports/optimise/convergence.png of 2026-12-13 (studies/optimise.toml, 385 evaluations)
    let rise = vec![
        (1.0, 81.0),
        (4.0, 85.4),
        (36.0, 111.8),
        (41.0, 121.3),
        (44.0, 122.5),
        (48.0, 136.2),
        (53.0, 138.4),
        (55.0, 143.0),
        (64.0, 143.9),
        (66.0, 149.4),
        (82.0, 151.8),
        (84.0, 152.9),
        (87.0, 153.0),
        (90.0, 153.7),
        (102.0, 155.6),
        (105.0, 157.5),
        (106.0, 161.1),
        (117.0, 165.2),
        (131.0, 167.9),
        (136.0, 168.7),
        (142.0, 168.9),
        (145.0, 169.7),
        (148.0, 176.1),
        (173.0, 178.8),
        (176.0, 180.4),
        (177.0, 180.7),
        (183.0, 181.3),
        (191.0, 185.4),
        (194.0, 187.0),
        (236.0, 187.6),
        (237.0, 187.7),
        (259.0, 188.4),
        (291.0, 188.5),
        (292.0, 188.5),
        (293.0, 188.5),
        (330.0, 188.6),
        (348.0, 188.6),
        (385.0, 188.6),
    ];
    let p = convergence_plot(rise, 81.0);
    // the data bounds, as `LinePlot::paint` passes them
    let (corner, _) = line::legend_corner(&p, Some((1.0, 385.0)), Some((81.0, 188.6)), 790);
    assert!(
        !matches!(
            corner,
            SeriesLabelPosition::LowerRight | SeriesLabelPosition::LowerLeft
        ),
        "legend over the flat line"
    );
}

/// Eleven convergence histories stacked over the whole plot (the Pareto study's per-cap runs,
/// 14 to 32 kg): every corner hides some of them, so the legend goes beside the plot; the
/// optimise study's single run keeps its legend inside, in the free upper-left corner.
#[test]
fn legend_goes_beside_a_plot_with_no_free_corner() {
    let runs: Vec<Series> = (0..11)
        .map(|k| {
            let base = 40.0 + 22.0 * k as f64;
            let pts = (0..250)
                .map(|e| {
                    (
                        1.0 + e as f64,
                        base + 30.0 * (1.0 - (-(e as f64) / 40.0).exp()),
                    )
                })
                .collect();
            series(
                &format!("{:.1} kg", 14.0 + 1.8 * k as f64),
                SeriesKind::Step,
                pts,
            )
        })
        .collect();
    let p = LinePlot {
        title: "Convergence of each cap's run".into(),
        x_label: "model evaluations of the run".into(),
        y_label: "best feasible F [Hz]".into(),
        series: runs,
        log_x: false,
        log_y: false,
    };
    let place = line::legend_place(&p, Some((1.0, 250.0)), Some((40.0, 290.0)), 790);
    assert!(
        matches!(place, line::LegendPlace::Beside(w) if w > 60 && w < 200),
        "{place:?}"
    );
    let fig = line_plot(&p).unwrap();
    assert!(fig.png.len() > 1000 && fig.svg.contains("32.0 kg"));

    let one = convergence_plot(
        vec![(1.0, 81.0), (40.0, 150.0), (100.0, 180.0), (473.0, 184.0)],
        80.98,
    );
    let place = line::legend_place(&one, Some((1.0, 473.0)), Some((80.98, 184.0)), 790);
    assert!(
        matches!(
            place,
            line::LegendPlace::Inside(SeriesLabelPosition::UpperLeft)
        ),
        "{place:?}"
    );
}

/// Issue 14 item 11: paper/map_f4.png's colour bar (122 to 129.9 Hz, a tick every 1 Hz)
/// read "122.0 .. 129.0": ticks at whole steps get no decimals, ticks at tenths one.
#[test]
fn colour_bar_ticks_have_the_decimals_of_their_step() {
    assert_eq!(tick_decimals(122.0, 129.9, 8), 0);
    let labels = linear_labels(122.0, 129.9, 8);
    assert!(labels.iter().all(|l| !l.contains('.')), "{labels:?}");
    assert_eq!(tick_decimals(0.0, 0.7, 8), 1);
    assert_eq!(tick_decimals(0.0, 0.07, 8), 2);
}

/// Issue 20 item 14, closed form: for the radial field v = r, the contour at level c is the
/// circle of radius c; marching squares interpolates linearly along the radial edges, which is
/// exact for v = r, so every segment end lies on it, one segment per azimuth sector.
#[test]
fn polar_contour_of_a_radial_field_is_its_circle() {
    let (s_max, rings, azimuths) = (0.5, 10, 36);
    let mut values = vec![0.0];
    for i in 1..=rings {
        for _ in 0..azimuths {
            values.push(s_max * i as f64 / rings as f64);
        }
    }
    let p = super::Polar {
        s_max,
        rings,
        azimuths,
        values,
        dots: vec![],
    };
    for c in [0.07, 0.26, 0.43] {
        let segs = p.contour(c);
        assert_eq!(segs.len(), azimuths, "level {c}");
        for s in &segs {
            for q in s {
                assert!((q.0.hypot(q.1) - c).abs() < 1e-12, "level {c}: {q:?}");
            }
        }
    }
    assert!(p.contour(0.6).is_empty(), "above every value: no line");
}

/// A polar map renders (PNG and SVG), and its colour scale covers the fine field, not only
/// the cells (a fine field reaches below the grid's least value on the rim).
#[test]
fn polar_map_renders() {
    let mut m = disk_map(9, "polar");
    let lo = m
        .values
        .iter()
        .flatten()
        .cloned()
        .fold(f64::INFINITY, f64::min);
    let mut values = vec![lo + 1.0];
    for i in 1..=8 {
        for j in 0..24 {
            values.push(lo + 1.0 + i as f64 * 0.5 + (j as f64 * 0.3).sin());
        }
    }
    values[30] = lo - 5.0;
    m.polar = Some(super::Polar {
        s_max: 0.5,
        rings: 8,
        azimuths: 24,
        values,
        dots: vec![(0.0, 0.0), (0.25, 0.0)],
    });
    let (clo, _) = super::heatmap::colour_range(&m);
    assert_eq!(clo, lo - 5.0);
    let fig = super::heatmap(&m).unwrap();
    assert!(!fig.png.is_empty() && fig.svg.contains("<svg"));
}

/// Contour values are round and printed as exactly as their step needs.
#[test]
fn contour_levels_print_their_step() {
    let (v, d) = super::heatmap::contour_levels(181.6, 201.4, 8);
    assert_eq!(d, 1, "{v:?}");
    assert_eq!(v.first().copied(), Some(182.5));
    let (v, d) = super::heatmap::contour_levels(80.9, 89.4, 8);
    assert_eq!((v[0], d), (82.0, 0), "step 2 over 80.9..89.4");
}
