//! Line and scatter charts on plotters' Cartesian axes (used by the compare report).

use super::{DrawResult, Figure, series_color};
use plotters::coord::Shift;
use plotters::prelude::*;

/// One series of a line chart.
pub struct Series {
    /// Legend label.
    pub label: String,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
    /// Dashed line (drawn as markers joined by a thinner line).
    pub dashed: bool,
    /// Colour index into the series palette.
    pub color: usize,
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
    let (top, bottom) = root.split_vertically(40);
    top.draw(&Text::new(
        title.clone(),
        (10, 4),
        ("sans-serif", 18).into_font(),
    ))?;
    let grey = ("sans-serif", 12).into_font().color(&RGBColor(70, 70, 70));
    top.draw(&Text::new(caption.clone(), (10, 24), grey))?;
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
        None => format!("{x}"),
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
        let bounds = bounds(this.series.iter().flat_map(|s| s.points.iter().copied()));
        let labels = [&this.title, &this.caption, &this.x_label, &this.y_label];
        let mut chart = axes(root, labels, bounds, this.x_ticks.as_deref())?;
        for s in &this.series {
            let color = series_color(s.color);
            let dashed = s.dashed;
            let legend = move |(x, y): (i32, i32)| {
                if dashed {
                    PathElement::new(vec![(x, y), (x + 6, y)], color.stroke_width(2))
                } else {
                    PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                }
            };
            if s.dashed {
                chart
                    .draw_series(DashedLineSeries::new(
                        s.points.clone(),
                        6,
                        4,
                        color.stroke_width(2),
                    ))?
                    .label(s.label.clone())
                    .legend(legend);
            } else {
                chart
                    .draw_series(LineSeries::new(s.points.clone(), color.stroke_width(2)))?
                    .label(s.label.clone())
                    .legend(legend);
            }
            let marker = if s.dashed { 3 } else { 4 };
            chart.draw_series(s.points.iter().map(|&p| {
                if s.dashed {
                    EmptyElement::at(p) + Cross::new((0, 0), marker, color.stroke_width(1))
                } else {
                    EmptyElement::at(p) + Cross::new((0, 0), 0, color.stroke_width(1))
                }
            }))?;
            chart.draw_series(
                s.points
                    .iter()
                    .map(|&p| Circle::new(p, marker, color.filled())),
            )?;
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
