//! Mass / first-mode-frequency trade-off plot.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{
    diamond, draw_boxed_label, draw_centered, draw_no_data, finite_bounds, fmt_sig,
    linear_formatter, linear_labels, pad_range, palette, pick_corner, render, star, text, unit_of,
    y_area_width, Figure, Marker, Paint, Result, GRID_GREY, LABEL_PX, LEGEND_PX, TICK_PX, TITLE_PX,
};

/// Pareto plot: first-mode frequency F (y) against total mass (x).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Pareto {
    pub title: String,
    /// Default (if empty): "total mass [kg]".
    pub x_label: String,
    /// Default (if empty): "first-mode frequency F [Hz]".
    pub y_label: String,
    /// All feasible evaluated designs as (mass, F); drawn as faint small
    /// points (thousands are fine).
    pub evaluated: Vec<(f64, f64)>,
    /// Non-dominated designs as (mass, F); sorted by mass before drawing and
    /// joined by a line with marked points.
    pub front: Vec<(f64, f64)>,
    /// Reference design (the paper's Table 1 design): red star with a text
    /// label. An empty label reads "reference design".
    pub reference: Option<Marker>,
    /// Optional chosen design: green diamond with a text label. An empty
    /// label reads "chosen design".
    pub chosen: Option<Marker>,
    /// How many of `evaluated` broke the mass cap of the run that evaluated them (the
    /// legend says so); `None` when unknown.
    pub over_cap: Option<usize>,
}

impl Pareto {
    /// The legend entry of the evaluated designs.
    pub fn evaluated_legend(&self, n: usize) -> String {
        match self.over_cap {
            Some(k) => format!(
                "evaluated designs ({n}; {k} infeasible in their run: over its cap or colliding)"
            ),
            None => format!(
                "evaluated designs ({n}; some infeasible in their run: over its cap or colliding)"
            ),
        }
    }
}

/// Renders the Pareto plot (900 x 650 px).
pub fn pareto_plot(p: &Pareto) -> Result<Figure> {
    render(900, 650, p)
}

const CLOUD: RGBColor = RGBColor(110, 110, 110);
const REF_RED: RGBColor = RGBColor(0xd6, 0x27, 0x28);
const CHOSEN_GREEN: RGBColor = RGBColor(0x2c, 0xa0, 0x2c);

fn finite(p: &(f64, f64)) -> bool {
    p.0.is_finite() && p.1.is_finite()
}

impl Paint for Pareto {
    fn paint<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        let (head, body) = root.split_vertically(46);
        draw_centered(&head, &self.title, &text(TITLE_PX))?;
        let x_label = if self.x_label.is_empty() {
            "total mass [kg]"
        } else {
            self.x_label.as_str()
        };
        let y_label = if self.y_label.is_empty() {
            "first-mode frequency F [Hz]"
        } else {
            self.y_label.as_str()
        };

        let highlights: Vec<(f64, f64)> = self
            .reference
            .iter()
            .chain(self.chosen.iter())
            .map(|m| (m.x, m.y))
            .collect();
        let all = || {
            self.evaluated
                .iter()
                .chain(self.front.iter())
                .chain(highlights.iter())
                .filter(|p| finite(p))
        };
        let xb = finite_bounds(all().map(|p| p.0));
        let yb = finite_bounds(all().map(|p| p.1));
        let (x0, x1) = pad_range(xb, 0.06);
        let (y0, y1) = pad_range(yb, 0.08);
        let fx = linear_formatter(x0, x1, 10);
        let fy = linear_formatter(y0, y1, 8);

        let mut chart = ChartBuilder::on(&body)
            .margin_left(10)
            .margin_right(30)
            .margin_bottom(10)
            .margin_top(5)
            .x_label_area_size(52)
            .y_label_area_size(y_area_width(&body, linear_labels(y0, y1, 8).into_iter()))
            .build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .x_labels(10)
            .y_labels(8)
            .x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .bold_line_style(GRID_GREY)
            .light_line_style(RGBColor(244, 244, 244))
            .max_light_lines(1)
            .label_style(text(TICK_PX))
            .axis_desc_style(text(LABEL_PX))
            .x_desc(x_label)
            .y_desc(y_label)
            .draw()?;

        let mut entries = 0;
        let cloud: Vec<(f64, f64)> = self.evaluated.iter().copied().filter(finite).collect();
        if !cloud.is_empty() {
            let style = CLOUD.mix(0.3).filled();
            chart
                .draw_series(cloud.iter().map(|&p| Circle::new(p, 2, style)))?
                .label(self.evaluated_legend(cloud.len()))
                .legend(move |(x, y)| Circle::new((x + 10, y), 3, CLOUD.mix(0.6).filled()));
            entries += 1;
        }

        let mut front: Vec<(f64, f64)> = self.front.iter().copied().filter(finite).collect();
        front.sort_by(|a, b| a.0.total_cmp(&b.0));
        if !front.is_empty() {
            let colour = palette(0);
            let line = colour.stroke_width(3);
            let pts = colour.filled();
            chart.draw_series(std::iter::once(PathElement::new(front.clone(), line)))?;
            chart
                .draw_series(front.iter().map(|&p| {
                    EmptyElement::at(p)
                        + Circle::new((0, 0), 5, pts)
                        + Circle::new((0, 0), 5, WHITE.stroke_width(1))
                }))?
                .label(format!("Pareto front ({} designs)", front.len()))
                .legend(move |(x, y)| {
                    EmptyElement::at((x, y))
                        + PathElement::new(vec![(0, 0), (20, 0)], line)
                        + Circle::new((10, 0), 5, pts)
                });
            entries += 1;
        }

        let (ux, uy) = (unit_of(x_label), unit_of(y_label));
        let describe = |m: &Marker, default: &str| {
            let name = if m.label.is_empty() {
                default.to_string()
            } else {
                m.label.clone()
            };
            let with_unit = |v: f64, u: Option<&str>| match u {
                Some(u) => format!("{} {}", fmt_sig(v, 4), u),
                None => fmt_sig(v, 4),
            };
            (
                name.clone(),
                format!("{name}: {}, {}", with_unit(m.x, ux), with_unit(m.y, uy)),
            )
        };

        let mut annotations = Vec::new();
        if let Some(m) = self
            .reference
            .as_ref()
            .filter(|m| m.x.is_finite() && m.y.is_finite())
        {
            let (name, note) = describe(m, "reference design");
            let shape = star(12.0);
            let s2 = star(8.0);
            chart
                .draw_series(std::iter::once(
                    EmptyElement::at((m.x, m.y))
                        + Polygon::new(shape.clone(), REF_RED.filled())
                        + PathElement::new(close(&shape), BLACK.stroke_width(1)),
                ))?
                .label(name)
                .legend(move |(x, y)| {
                    EmptyElement::at((x + 10, y))
                        + Polygon::new(s2.clone(), REF_RED.filled())
                        + PathElement::new(close(&s2), BLACK.stroke_width(1))
                });
            annotations.push((m.x, m.y, note));
            entries += 1;
        }
        if let Some(m) = self
            .chosen
            .as_ref()
            .filter(|m| m.x.is_finite() && m.y.is_finite())
        {
            let (name, note) = describe(m, "chosen design");
            let shape = diamond(9);
            let s2 = diamond(7);
            chart
                .draw_series(std::iter::once(
                    EmptyElement::at((m.x, m.y))
                        + Polygon::new(shape.clone(), CHOSEN_GREEN.filled())
                        + PathElement::new(close(&shape), BLACK.stroke_width(1)),
                ))?
                .label(name)
                .legend(move |(x, y)| {
                    EmptyElement::at((x + 10, y))
                        + Polygon::new(s2.clone(), CHOSEN_GREEN.filled())
                        + PathElement::new(close(&s2), BLACK.stroke_width(1))
                });
            annotations.push((m.x, m.y, note));
            entries += 1;
        }

        let plot = chart.plotting_area().strip_coord_spec();
        let (bx, by) = chart.plotting_area().get_base_pixel();
        let (pw, _) = plot.dim_in_pixel();
        let style = text(LEGEND_PX);
        let mut used_rows: Vec<i32> = Vec::new();
        for (x, y, note) in &annotations {
            let (px, py) = chart.backend_coord(&(*x, *y));
            let (px, py) = (px - bx, py - by);
            let (tw, th) = plot.estimate_text_size(note, &style).unwrap_or((0, 0));
            let lx = if px + 16 + tw as i32 + 6 < pw as i32 {
                px + 16
            } else {
                px - 16 - tw as i32
            };
            let mut ly = py - 16 - th as i32;
            if ly < 4 {
                ly = py + 14;
            }
            // Keep two annotations from overlapping each other.
            while used_rows.iter().any(|r| (r - ly).abs() < th as i32 + 8) {
                ly += th as i32 + 8;
            }
            used_rows.push(ly);
            draw_boxed_label(&plot, note, (lx, ly), &style)?;
        }

        if entries == 0 {
            draw_no_data(&plot, "no data")?;
        } else {
            let samples = all().map(|&(x, y)| ((x - x0) / (x1 - x0), (y - y0) / (y1 - y0)));
            chart
                .configure_series_labels()
                .position(pick_corner(samples, entries, 0.42))
                .margin(12)
                .legend_area_size(30)
                .label_font(text(LEGEND_PX))
                .background_style(WHITE.mix(0.9))
                .border_style(BLACK.mix(0.5))
                .draw()?;
        }
        Ok(())
    }
}

fn close(pts: &[(i32, i32)]) -> Vec<(i32, i32)> {
    let mut v = pts.to_vec();
    if let Some(&p) = pts.first() {
        v.push(p);
    }
    v
}
