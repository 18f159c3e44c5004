//! Line and scatter charts on plotters' Cartesian axes (used by the compare report), with the
//! report's plot conventions: a dashed line is drawn dashed in the plot *and* in its legend
//! sample, every series has its own marker shape ([`Marker`]; a dashed series' markers are
//! open), and a series may carry vertical error bars (the report's 95 % CI half-widths).

use super::{DrawResult, Figure, series_color};
use plotters::coord::Shift;
use plotters::prelude::*;

/// The marker shape of a series.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Marker {
    /// A circle.
    Circle,
    /// A square.
    Square,
    /// A triangle pointing up.
    TriangleUp,
    /// A diamond.
    Diamond,
    /// A triangle pointing down.
    TriangleDown,
}

impl Marker {
    /// The shapes in the order series get them.
    pub const ALL: [Marker; 5] = [
        Marker::Circle,
        Marker::Square,
        Marker::TriangleUp,
        Marker::Diamond,
        Marker::TriangleDown,
    ];

    /// The `i`-th shape (cycling).
    pub fn nth(i: usize) -> Marker {
        Self::ALL[i % Self::ALL.len()]
    }

    /// The outline of the shape around (0, 0), backend pixels, `r` its half-size.
    pub fn outline(self, r: i32) -> Vec<(i32, i32)> {
        match self {
            Marker::Circle => (0..16)
                .map(|k| {
                    let a = f64::from(k) * std::f64::consts::TAU / 16.0;
                    (
                        (f64::from(r) * a.cos()).round() as i32,
                        (f64::from(r) * a.sin()).round() as i32,
                    )
                })
                .collect(),
            Marker::Square => vec![(-r, -r), (r, -r), (r, r), (-r, r)],
            Marker::TriangleUp => vec![(0, -r - 1), (r + 1, r), (-r - 1, r)],
            Marker::Diamond => vec![(0, -r - 1), (r + 1, 0), (0, r + 1), (-r - 1, 0)],
            Marker::TriangleDown => vec![(0, r + 1), (r + 1, -r), (-r - 1, -r)],
        }
    }
}

/// One series of a line chart.
pub struct Series {
    /// Legend label.
    pub label: String,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
    /// Dashed line with open markers (solid line and filled markers otherwise).
    pub dashed: bool,
    /// Colour index into the series palette.
    pub color: usize,
    /// Marker shape.
    pub marker: Marker,
    /// Vertical error bar half-width per point (same order as `points`; empty or non-finite
    /// entries: no bar).
    pub y_err: Vec<f64>,
}

/// Half-size of a series marker, px.
const MARKER_R: i32 = 4;

/// Draws `marker` at `p` (filled, or open with a white inside).
fn marker_elements<DB: DrawingBackend>(
    chart: &mut Axes<'_, DB>,
    points: &[(f64, f64)],
    marker: Marker,
    color: RGBColor,
    open: bool,
) -> DrawResult<DB> {
    let shape = marker.outline(MARKER_R);
    let fill = if open { WHITE.filled() } else { color.filled() };
    chart.draw_series(
        points
            .iter()
            .map(|&p| EmptyElement::at(p) + Polygon::new(shape.clone(), fill)),
    )?;
    let mut closed = shape.clone();
    closed.push(shape[0]);
    chart.draw_series(
        points.iter().map(|&p| {
            EmptyElement::at(p) + PathElement::new(closed.clone(), color.stroke_width(2))
        }),
    )?;
    Ok(())
}

/// A line chart with legend.
pub struct LineChart {
    /// Title.
    pub title: String,
    /// X-axis label.
    pub x_label: String,
    /// Y-axis label.
    pub y_label: String,
    /// Series.
    pub series: Vec<Series>,
    /// Caption line under the title.
    pub caption: String,
    /// Category names for x = 1, 2, ... (a categorical x axis), or `None` for numbers.
    pub x_ticks: Option<Vec<String>>,
}

fn bounds(points: impl Iterator<Item = (f64, f64)>) -> ((f64, f64), (f64, f64)) {
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for (x, y) in points.filter(|(x, y)| x.is_finite() && y.is_finite()) {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if !x0.is_finite() {
        return ((0.0, 1.0), (0.0, 1.0));
    }
    let pad = |a: f64, b: f64| {
        let d = if b > a {
            (b - a) * 0.08
        } else {
            a.abs().max(1e-9) * 0.1
        };
        (a - d, b + d)
    };
    (pad(x0, x1), pad(y0, y1))
}

type Axes<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// White background, title and caption, and labelled Cartesian axes over `bounds`.
fn axes<'a, DB: DrawingBackend>(
    root: &'a DrawingArea<DB, Shift>,
    [title, caption, x_label, y_label]: [&String; 4],
    ((x0, x1), (y0, y1)): ((f64, f64), (f64, f64)),
    x_ticks: Option<&[String]>,
) -> Result<Axes<'a, DB>, DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    // The caption may have several lines ('\n'), 14 px each.
    let lines: Vec<&str> = caption.lines().collect();
    let (top, bottom) = root.split_vertically(26 + 14 * lines.len().max(1) as i32);
    top.draw(&Text::new(
        title.clone(),
        (10, 4),
        ("sans-serif", 18).into_font(),
    ))?;
    let grey = ("sans-serif", 12).into_font().color(&RGBColor(70, 70, 70));
    for (i, line) in lines.iter().enumerate() {
        top.draw(&Text::new(
            line.to_string(),
            (10, 24 + 14 * i as i32),
            grey.clone(),
        ))?;
    }
    let mut chart = ChartBuilder::on(&bottom)
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    let tick = |x: &f64| match x_ticks {
        // Categorical axis: label integer positions 1..=n with the given names.
        Some(names) => {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 1.0 && (i as usize) <= names.len() {
                names[i as usize - 1].clone()
            } else {
                String::new()
            }
        }
        // Ten significant digits: 0.6, not the 0.6000000000000001 of the tick arithmetic.
        None => format!("{}", format!("{x:.9e}").parse::<f64>().unwrap_or(*x)),
    };
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(x_label.clone())
        .y_desc(y_label.clone())
        .label_style(("sans-serif", 12))
        .x_label_formatter(&tick);
    if let Some(names) = x_ticks {
        mesh.x_labels(names.len() * 2 + 1);
    }
    mesh.draw()?;
    Ok(chart)
}

/// A line chart with some points marked as flagged (outside the model's validity): each such
/// point gets a black ring and the caption says what the ring means.
pub struct FlaggedLineChart {
    /// The chart.
    pub chart: LineChart,
    /// The flagged (x, y) points.
    pub flagged: Vec<(f64, f64)>,
}

impl Figure for FlaggedLineChart {
    fn size(&self) -> (u32, u32) {
        self.chart.size()
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        draw_line_chart(&self.chart, &self.flagged, root)
    }
}

impl Figure for LineChart {
    fn size(&self) -> (u32, u32) {
        (1000, 620)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        draw_line_chart(self, &[], root)
    }
}

fn draw_line_chart<DB: DrawingBackend>(
    this: &LineChart,
    flagged: &[(f64, f64)],
    root: &DrawingArea<DB, Shift>,
) -> DrawResult<DB> {
    {
        let bounds = bounds(this.series.iter().flat_map(|s| {
            s.points.iter().enumerate().flat_map(|(i, &(x, y))| {
                let e = s
                    .y_err
                    .get(i)
                    .copied()
                    .filter(|e| e.is_finite())
                    .unwrap_or(0.0);
                [(x, y - e), (x, y + e)]
            })
        }));
        let labels = [&this.title, &this.caption, &this.x_label, &this.y_label];
        let mut chart = axes(root, labels, bounds, this.x_ticks.as_deref())?;
        for s in &this.series {
            // Slightly transparent lines: where two series coincide, both stay visible.
            let color = series_color(s.color);
            let line = color.mix(0.85).stroke_width(2);
            let (dashed, marker) = (s.dashed, s.marker);
            let legend = move |(x, y): (i32, i32)| {
                let shape: Vec<(i32, i32)> = marker.outline(MARKER_R - 1);
                let mut closed = shape.clone();
                closed.push(shape[0]);
                // Dashed: three 5 px dashes; solid: the same three pieces, joined.
                let seg: [(i32, i32); 3] = if dashed {
                    [(0, 5), (9, 14), (18, 23)]
                } else {
                    [(0, 8), (8, 16), (16, 23)]
                };
                let piece = |k: usize| {
                    PathElement::new(vec![(seg[k].0, 0), (seg[k].1, 0)], color.stroke_width(2))
                };
                let fill = if dashed {
                    WHITE.filled()
                } else {
                    color.filled()
                };
                let centred =
                    |v: &[(i32, i32)]| v.iter().map(|&(a, b)| (a + 11, b)).collect::<Vec<_>>();
                EmptyElement::at((x, y))
                    + piece(0)
                    + piece(1)
                    + piece(2)
                    + Polygon::new(centred(&shape), fill)
                    + PathElement::new(centred(&closed), color.stroke_width(1))
            };
            if s.dashed {
                chart
                    .draw_series(DashedLineSeries::new(s.points.clone(), 7, 5, line))?
                    .label(s.label.clone())
                    .legend(legend);
            } else {
                chart
                    .draw_series(LineSeries::new(s.points.clone(), line))?
                    .label(s.label.clone())
                    .legend(legend);
            }
            chart.draw_series(
                s.points
                    .iter()
                    .zip(&s.y_err)
                    .filter(|(_, e)| e.is_finite() && **e > 0.0)
                    .map(|(&(x, y), &e)| {
                        ErrorBar::new_vertical(x, y - e, y, y + e, color.stroke_width(1), 8)
                    }),
            )?;
            marker_elements(&mut chart, &s.points, s.marker, color, s.dashed)?;
        }
        chart.draw_series(
            flagged
                .iter()
                .map(|&p| Circle::new(p, 8, BLACK.stroke_width(2))),
        )?;
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 11))
            .position(SeriesLabelPosition::UpperLeft)
            .draw()?;
        Ok(())
    }
}

/// A labelled scatter plot (one point per item).
pub struct Scatter {
    /// Title.
    pub title: String,
    /// Caption line.
    pub caption: String,
    /// X-axis label.
    pub x_label: String,
    /// Y-axis label.
    pub y_label: String,
    /// (label, x, y, x_err, y_err) per point; errors are half-widths (0 for none).
    pub points: Vec<(String, f64, f64, f64, f64)>,
}

impl Figure for Scatter {
    fn size(&self) -> (u32, u32) {
        (1000, 640)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let bounds = bounds(
            self.points
                .iter()
                .flat_map(|p| [(p.1 - p.3, p.2 - p.4), (p.1 + p.3, p.2 + p.4)]),
        );
        let mut chart = axes(
            root,
            [&self.title, &self.caption, &self.x_label, &self.y_label],
            bounds,
            None,
        )?;
        for (i, (label, x, y, ex, ey)) in self.points.iter().enumerate() {
            let c = series_color(i);
            if *ex > 0.0 {
                chart.draw_series(std::iter::once(PathElement::new(
                    vec![(x - ex, *y), (x + ex, *y)],
                    c.stroke_width(1),
                )))?;
            }
            if *ey > 0.0 {
                chart.draw_series(std::iter::once(PathElement::new(
                    vec![(*x, y - ey), (*x, y + ey)],
                    c.stroke_width(1),
                )))?;
            }
            chart.draw_series(std::iter::once(Circle::new((*x, *y), 5, c.filled())))?;
            chart.draw_series(std::iter::once(Text::new(
                label.clone(),
                (*x, *y),
                ("sans-serif", 12).into_font(),
            )))?;
        }
        Ok(())
    }
}
