//! x-y line plots (convergence histories, mesh convergence, ...).

use plotters::chart::SeriesAnno;
use plotters::coord::combinators::BindKeyPoints;
use plotters::coord::ranged1d::{AsRangedCoord, Ranged, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;

use super::{
    draw_centered, draw_no_data, finite_bounds, fmt_general, legend_width, linear_formatter,
    linear_labels, log_ticks, pad_log_range, pad_range, palette, pick_corner_counted, render, text,
    y_area_width, Figure, Paint, Result, GRID_GREY, LABEL_PX, LEGEND_PX, TICK_PX, TITLE_PX,
};

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SeriesKind {
    /// Straight segments between consecutive points.
    #[default]
    Line,
    /// Markers only.
    Points,
    /// Segments with a marker at every point.
    LineAndPoints,
    /// Post-step: each value holds until the next x (e.g. best-so-far against
    /// evaluations).
    Step,
}

/// One data series. Points are drawn in the given order; non-finite points
/// (and non-positive ones on a log axis) leave a gap.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Series {
    /// Legend entry; an empty name keeps the series out of the legend.
    pub name: String,
    pub points: Vec<(f64, f64)>,
    pub kind: SeriesKind,
    /// Index into the categorical palette (Tableau 10, wraps around);
    /// `None` = the series' position in the list.
    pub colour: Option<usize>,
}

/// A line plot with legend.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LinePlot {
    pub title: String,
    /// Axis labels with units, e.g. "evaluations [-]", "best feasible F [Hz]".
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    /// Logarithmic x axis (non-positive x values are skipped).
    pub log_x: bool,
    /// Logarithmic y axis (non-positive y values are skipped).
    pub log_y: bool,
}

/// Renders a line plot (900 x 650 px).
pub fn line_plot(plot: &LinePlot) -> Result<Figure> {
    render(900, 650, plot)
}

impl Paint for LinePlot {
    fn paint<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        let (head, body) = root.split_vertically(46);
        draw_centered(&head, &self.title, &text(TITLE_PX))?;

        let ok = |v: f64, log: bool| v.is_finite() && (!log || v > 0.0);
        let usable = |&(x, y): &(f64, f64)| ok(x, self.log_x) && ok(y, self.log_y);
        let pts = || {
            self.series
                .iter()
                .flat_map(|s| s.points.iter().copied())
                .filter(usable)
        };
        let xb = finite_bounds(pts().map(|p| p.0));
        let yb = finite_bounds(pts().map(|p| p.1));
        let empty = xb.is_none();

        let place = legend_place(self, xb, yb, body.dim_in_pixel().0);
        let (x0, x1) = if self.log_x {
            pad_log_range(xb)
        } else {
            pad_range(xb, 0.03)
        };
        let (y0, y1) = if self.log_y {
            pad_log_range(yb)
        } else {
            pad_range(yb, 0.06)
        };
        let (xt, xl) = log_ticks(x0, x1);
        let (yt, yl) = log_ticks(y0, y1);
        let y_labels = if self.log_y {
            yt.iter().map(|v| fmt_general(*v)).collect()
        } else {
            linear_labels(y0, y1, Y_TICKS)
        };
        let y_area = y_area_width(&body, y_labels.into_iter());
        let fx = linear_formatter(x0, x1, X_TICKS);
        let fy = linear_formatter(y0, y1, Y_TICKS);
        // Built only for log axes (the bounds are positive there).
        let lx = || {
            (x0..x1)
                .log_scale()
                .with_key_points(xt.clone())
                .with_light_points(xl.clone())
        };
        let ly = || {
            (y0..y1)
                .log_scale()
                .with_key_points(yt.clone())
                .with_light_points(yl.clone())
        };
        let c = (place, empty, y_area);
        match (self.log_x, self.log_y) {
            (false, false) => draw_chart(&body, self, x0..x1, y0..y1, &fx, &fy, c),
            (true, false) => draw_chart(&body, self, lx(), y0..y1, &log_fmt, &fy, c),
            (false, true) => draw_chart(&body, self, x0..x1, ly(), &fx, &log_fmt, c),
            (true, true) => draw_chart(&body, self, lx(), ly(), &log_fmt, &log_fmt, c),
        }
    }
}

const X_TICKS: usize = 10;
const Y_TICKS: usize = 8;

fn log_fmt(v: &f64) -> String {
    fmt_general(*v)
}

/// Where the legend goes: in the corner of the plot that covers the fewest data points, or
/// beside the plot when even that corner covers more than [`INSIDE_MAX_SHARE`] of them.
#[derive(Debug, Clone)]
pub(super) enum LegendPlace {
    Inside(SeriesLabelPosition),
    /// In a margin right of the plot, this many pixels wide.
    Beside(u32),
}

/// Share of the data samples a legend inside the plot may cover (the Pareto study's 11
/// convergence histories fill every corner: its best corner hid 4 % of them).
const INSIDE_MAX_SHARE: f64 = 0.01;

/// Picks the legend's place (segments are sampled too, so a long line through a corner
/// counts).
pub(super) fn legend_place(
    p: &LinePlot,
    xb: Option<(f64, f64)>,
    yb: Option<(f64, f64)>,
    plot_px: u32,
) -> LegendPlace {
    let (corner, share) = legend_corner(p, xb, yb, plot_px);
    if share > INSIDE_MAX_SHARE {
        let named = p.series.iter().filter(|s| !s.name.is_empty());
        let chars = named.map(|s| s.name.chars().count()).max().unwrap_or(0) as f64;
        LegendPlace::Beside((0.55 * LEGEND_PX * chars + 60.0).ceil() as u32)
    } else {
        LegendPlace::Inside(corner)
    }
}

/// The legend corner that covers the fewest data points, and the share of the samples it
/// covers.
pub(super) fn legend_corner(
    p: &LinePlot,
    xb: Option<(f64, f64)>,
    yb: Option<(f64, f64)>,
    plot_px: u32,
) -> (SeriesLabelPosition, f64) {
    let (Some((x0, x1)), Some((y0, y1))) = (xb, yb) else {
        return (SeriesLabelPosition::UpperRight, 0.0);
    };
    let t = |v: f64, lo: f64, hi: f64, log: bool| {
        let (v, lo, hi) = if log {
            (v.ln(), lo.ln(), hi.ln())
        } else {
            (v, lo, hi)
        };
        if hi > lo {
            (v - lo) / (hi - lo)
        } else {
            0.5
        }
    };
    let mut samples = Vec::new();
    for s in &p.series {
        for (i, a) in s.points.iter().enumerate() {
            let b = s.points.get(i + 1).unwrap_or(a);
            let usable = |x: f64, y: f64| {
                x.is_finite() && y.is_finite() && (!p.log_x || x > 0.0) && (!p.log_y || y > 0.0)
            };
            // Sample every segment at least every 2 % of the plot, so that a long flat line
            // (the study design's constant F across a whole run) counts in every corner it
            // crosses, not only near its ends.
            let steps = if usable(a.0, a.1) && usable(b.0, b.1) {
                let dx = t(b.0, x0, x1, p.log_x) - t(a.0, x0, x1, p.log_x);
                let dy = t(b.1, y0, y1, p.log_y) - t(a.1, y0, y1, p.log_y);
                ((dx.abs() + dy.abs()) / 0.02).ceil().clamp(4.0, 100.0) as usize
            } else {
                4
            };
            for k in 0..steps {
                let f = k as f64 / steps as f64;
                let x = a.0 + (b.0 - a.0) * f;
                let y = if s.kind == SeriesKind::Step {
                    a.1
                } else {
                    a.1 + (b.1 - a.1) * f
                };
                if usable(x, y) {
                    samples.push((t(x, x0, x1, p.log_x), t(y, y0, y1, p.log_y)));
                }
            }
        }
    }
    let named = || p.series.iter().filter(|s| !s.name.is_empty());
    let bw = legend_width(named().map(|s| s.name.as_str()), plot_px);
    pick_corner_counted(samples.into_iter(), named().count(), bw)
}

/// Splits a series into runs of usable points (gaps at unusable ones).
fn runs(points: &[(f64, f64)], usable: impl Fn(&(f64, f64)) -> bool) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    for p in points {
        if usable(p) {
            out.last_mut().expect("non-empty").push(*p);
        } else if !out.last().expect("non-empty").is_empty() {
            out.push(Vec::new());
        }
    }
    out.retain(|r| !r.is_empty());
    out
}

fn step_path(run: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut path = Vec::with_capacity(run.len() * 2);
    for (i, p) in run.iter().enumerate() {
        if i > 0 {
            path.push((p.0, run[i - 1].1));
        }
        path.push(*p);
    }
    path
}

#[allow(clippy::too_many_arguments)]
fn draw_chart<DB, XR, YR>(
    area: &DrawingArea<DB, Shift>,
    p: &LinePlot,
    xr: XR,
    yr: YR,
    fx: &dyn Fn(&f64) -> String,
    fy: &dyn Fn(&f64) -> String,
    (place, empty, y_area): (LegendPlace, bool, u32),
) -> Result<()>
where
    DB: DrawingBackend,
    XR: AsRangedCoord<Value = f64>,
    YR: AsRangedCoord<Value = f64>,
    XR::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
    YR::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let (area, side) = match place {
        LegendPlace::Beside(w) => {
            let (plot, side) = area.split_horizontally(area.dim_in_pixel().0.saturating_sub(w));
            (plot, Some(side))
        }
        LegendPlace::Inside(_) => (area.clone(), None),
    };
    let mut chart = ChartBuilder::on(&area)
        .margin_left(10)
        .margin_right(30)
        .margin_bottom(10)
        .margin_top(5)
        .x_label_area_size(52)
        .y_label_area_size(y_area)
        .build_cartesian_2d(xr, yr)?;
    chart
        .configure_mesh()
        .x_labels(X_TICKS)
        .y_labels(Y_TICKS)
        .x_label_formatter(fx)
        .y_label_formatter(fy)
        .bold_line_style(GRID_GREY)
        .light_line_style(RGBColor(244, 244, 244))
        .max_light_lines(1)
        .label_style(text(TICK_PX))
        .axis_desc_style(text(LABEL_PX))
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .draw()?;

    let usable = |&(x, y): &(f64, f64)| {
        x.is_finite() && y.is_finite() && (!p.log_x || x > 0.0) && (!p.log_y || y > 0.0)
    };
    let mut any_label = false;
    let mut entries = Vec::new();
    for (i, s) in p.series.iter().enumerate() {
        let colour = palette(s.colour.unwrap_or(i));
        let line_style = colour.stroke_width(2);
        let point_style = colour.filled();
        let rs = runs(&s.points, usable);
        let with_line = matches!(
            s.kind,
            SeriesKind::Line | SeriesKind::LineAndPoints | SeriesKind::Step
        );
        let with_points = matches!(s.kind, SeriesKind::Points | SeriesKind::LineAndPoints)
            // A lone point of a line series would otherwise be invisible.
            || (with_line && rs.iter().all(|r| r.len() == 1));
        let mut first = true;
        let legend_kind = if with_line && with_points {
            SeriesKind::LineAndPoints
        } else {
            s.kind
        };
        for r in &rs {
            if with_line && r.len() > 1 {
                let path = if s.kind == SeriesKind::Step {
                    step_path(r)
                } else {
                    r.clone()
                };
                let anno =
                    chart.draw_series(std::iter::once(PathElement::new(path, line_style)))?;
                if first {
                    register(anno, &s.name, legend_kind, line_style, point_style);
                    first = false;
                }
            }
            if with_points {
                let size = if s.kind == SeriesKind::Points { 3 } else { 4 };
                let anno =
                    chart.draw_series(r.iter().map(|&q| Circle::new(q, size, point_style)))?;
                if first {
                    register(anno, &s.name, legend_kind, line_style, point_style);
                    first = false;
                }
            }
        }
        if !first && !s.name.is_empty() {
            any_label = true;
            entries.push((s.name.as_str(), legend_kind, line_style, point_style));
        }
    }

    if empty {
        draw_no_data(&chart.plotting_area().strip_coord_spec(), "no data")?;
    }
    if let (Some(side), true) = (&side, any_label) {
        draw_side_legend(side, &entries)?;
    } else if let (LegendPlace::Inside(corner), true) = (place, any_label) {
        chart
            .configure_series_labels()
            .position(corner)
            .margin(12)
            .legend_area_size(30)
            .label_font(text(LEGEND_PX))
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK.mix(0.5))
            .draw()?;
    }
    Ok(())
}

/// A legend in its own area beside the plot: one row a series (its sample line and marker,
/// then its name), in a bordered box at the top.
fn draw_side_legend<DB: DrawingBackend>(
    side: &DrawingArea<DB, Shift>,
    entries: &[(&str, SeriesKind, ShapeStyle, ShapeStyle)],
) -> Result<()> {
    const ROW: i32 = 22;
    const TOP: i32 = 8;
    let w = side.dim_in_pixel().0 as i32;
    let h = TOP + ROW * entries.len() as i32 + 6;
    side.draw(&Rectangle::new(
        [(2, TOP - 6), (w - 6, h)],
        ShapeStyle::from(&BLACK.mix(0.5)).stroke_width(1),
    ))?;
    let font = text(LEGEND_PX);
    for (k, (name, kind, line, point)) in entries.iter().enumerate() {
        let y = TOP + ROW * k as i32 + ROW / 2;
        if *kind != SeriesKind::Points {
            side.draw(&PathElement::new(vec![(10, y), (30, y)], *line))?;
        }
        if matches!(kind, SeriesKind::Points | SeriesKind::LineAndPoints) {
            side.draw(&Circle::new((20, y), 4, *point))?;
        }
        let style = font.clone().pos(plotters::style::text_anchor::Pos::new(
            plotters::style::text_anchor::HPos::Left,
            plotters::style::text_anchor::VPos::Center,
        ));
        side.draw_text(name, &style, (38, y))?;
    }
    Ok(())
}

fn register<'a, DB: DrawingBackend + 'a>(
    anno: &mut SeriesAnno<'a, DB>,
    name: &str,
    kind: SeriesKind,
    line_style: ShapeStyle,
    point_style: ShapeStyle,
) {
    if name.is_empty() {
        return;
    }
    // One element type for all kinds: invisible parts are transparent.
    let invisible = ShapeStyle::from(&TRANSPARENT);
    let (lstyle, pstyle) = match kind {
        SeriesKind::Points => (invisible, point_style),
        SeriesKind::LineAndPoints => (line_style, point_style),
        _ => (line_style, invisible),
    };
    anno.label(name).legend(move |(x, y)| {
        EmptyElement::at((x, y))
            + PathElement::new(vec![(0, 0), (20, 0)], lstyle)
            + Circle::new((10, 0), 4, pstyle)
    });
}
