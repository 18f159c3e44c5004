//! The estimated displacement PSD of a road profile (Welch, both tracks) on log–log axes over
//! the ISO 8608 class ladder: each class A–H is the band between its bounds
//! `Gd(n0)·(n/n0)^−2` with Gd(n0) = 8e-6·4^(k−1) and 32e-6·4^(k−1) m³, so a profile's class
//! is read off the band its PSD runs in.

use super::{DrawResult, Figure};
use plotters::coord::Shift;
use plotters::prelude::*;
use ridesim_road::{Iso8608Class, N0_CYCLES_PER_M, ProfileAnalysis};

/// The PSD figure.
pub struct PsdFigure {
    /// Title line.
    pub title: String,
    /// Caption lines under the plot.
    pub caption: Vec<String>,
    /// Bins (n, G_left, G_right) with n > 0, cycles/m and m³.
    pub bins: Vec<(f64, f64, f64)>,
    /// Estimated Gd(n0) (w = 2), m³.
    pub gd_n0_m3: f64,
    /// Frequency range of the plot, cycles/m.
    pub n_range: (f64, f64),
    /// Fit band, cycles/m.
    pub fit_band: (f64, f64),
}

impl PsdFigure {
    /// The figure of an analysed profile named `name`.
    pub fn new(a: &ProfileAnalysis, name: &str) -> Self {
        let nyq = 0.5 / a.dx_m;
        let n_hi = (a.fit_n_max_cycles_per_m * 1.1).min(nyq);
        let n_lo = (a.psd.dn_cycles_per_m).max(1e-3);
        let bins = a
            .psd
            .n_cycles_per_m
            .iter()
            .enumerate()
            .filter(|(_, n)| **n >= n_lo && **n <= n_hi)
            .map(|(i, n)| (*n, a.psd.left_m3[i], a.psd.right_m3[i]))
            .filter(|(_, l, r)| *l > 0.0 && *r > 0.0)
            .collect();
        PsdFigure {
            title: format!("Road displacement PSD of {name} vs ISO 8608 classes"),
            caption: vec![
                format!(
                    "Estimated class {} (Gd(n0) = {:.1}e-6 m³ at n0 = 0.1 cycles/m, w = 2); free fit w = {:.2} / {:.2} (left / right).",
                    a.class,
                    a.gd_n0_m3 * 1e6,
                    a.left.free_waviness,
                    a.right.free_waviness
                ),
                format!(
                    "Welch: Hann, {} segments of {:.1} m, 50 % overlap, one-sided. Bands: class bounds Gd(n0)·(n/n0)^-2, means 16e-6·4^(k-1) m³.",
                    a.psd.segments,
                    1.0 / a.psd.dn_cycles_per_m
                ),
            ],
            bins,
            gd_n0_m3: a.gd_n0_m3,
            n_range: (n_lo, n_hi),
            fit_band: (a.fit_n_min_cycles_per_m, a.fit_n_max_cycles_per_m),
        }
    }
}

/// The ISO power law through Gd(n0) = `gd`, m³.
fn iso(gd: f64, n: f64) -> f64 {
    gd * (n / N0_CYCLES_PER_M).powi(-2)
}

const CLASS_COLORS: [RGBColor; 2] = [RGBColor(236, 242, 250), RGBColor(250, 244, 232)];

impl Figure for PsdFigure {
    fn size(&self) -> (u32, u32) {
        (1000, 720)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        root.fill(&WHITE)?;
        let (n0, n1) = self.n_range;
        let (mut y0, mut y1) = (f64::INFINITY, 0.0f64);
        let (f0, f1) = self.fit_band;
        for &(_, l, r) in self.bins.iter().filter(|b| b.0 >= f0 && b.0 <= f1) {
            y0 = y0.min(l.min(r));
            y1 = y1.max(l.max(r));
        }
        if !(y0.is_finite() && y1 > 0.0) {
            (y0, y1) = (iso(self.gd_n0_m3, n1), iso(self.gd_n0_m3, n0));
        }
        let (y0, y1) = (y0 / 4.0, y1 * 4.0);
        let (body, footer) = root.split_vertically(720 - 20 * self.caption.len() as u32 - 10);
        let mut chart = ChartBuilder::on(&body)
            .caption(&self.title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(80)
            .build_cartesian_2d((n0..n1).log_scale(), (y0..y1).log_scale())?;
        chart
            .configure_mesh()
            .x_desc("spatial frequency n [cycles/m]")
            .y_desc("displacement PSD Gd(n) [m³]")
            .x_label_formatter(&|v| format!("{v:.3}"))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;

        // Class bands, clamped to the plotted y range so each polygon stays inside the chart.
        let xs: Vec<f64> = (0..=40)
            .map(|i| n0 * (n1 / n0).powf(i as f64 / 40.0))
            .collect();
        let clamp = |y: f64| y.clamp(y0, y1);
        for (k, class) in Iso8608Class::ALL.into_iter().enumerate() {
            let lo = class.lower_bound_gd_n0_m3();
            let hi = class.upper_bound_gd_n0_m3();
            let mut poly: Vec<(f64, f64)> = xs
                .iter()
                .map(|&x| (x, clamp(lo.map_or(y0, |g| iso(g, x)))))
                .collect();
            poly.extend(
                xs.iter()
                    .rev()
                    .map(|&x| (x, clamp(hi.map_or(y1, |g| iso(g, x))))),
            );
            chart.draw_series(std::iter::once(Polygon::new(
                poly,
                CLASS_COLORS[k % 2].filled(),
            )))?;
            if let Some(g) = hi {
                chart.draw_series(LineSeries::new(
                    xs.iter().map(|&x| (x, clamp(iso(g, x)))),
                    RGBColor(170, 170, 190),
                ))?;
            }
        }
        let left = RGBColor(31, 119, 180);
        let right = RGBColor(214, 39, 40);
        chart
            .draw_series(LineSeries::new(
                self.bins.iter().map(|b| (b.0, clamp(b.1))),
                left.stroke_width(1),
            ))?
            .label("left track")
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], left));
        chart
            .draw_series(LineSeries::new(
                self.bins.iter().map(|b| (b.0, clamp(b.2))),
                right.stroke_width(1),
            ))?
            .label("right track")
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], right));
        let g = self.gd_n0_m3;
        chart
            .draw_series(LineSeries::new(
                [f0.max(n0), f1.min(n1)].map(|x| (x, clamp(iso(g, x)))),
                BLACK.stroke_width(2),
            ))?
            .label("fit, w = 2 (fit band)")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2)));
        for class in Iso8608Class::ALL {
            // Label (drawn over the curves) on the class-mean line, near the right edge where it is visible.
            let mean = class.gd_n0_m3();
            if let Some(&x) = xs
                .iter()
                .rev()
                .skip(2)
                .find(|&&x| iso(mean, x) > y0 * 1.5 && iso(mean, x) < y1 / 1.5)
            {
                let font = ("sans-serif", 18)
                    .into_font()
                    .style(FontStyle::Bold)
                    .color(&RGBColor(60, 60, 100));
                let label = EmptyElement::at((x, iso(mean, x)))
                    + Rectangle::new([(-9, -11), (11, 11)], WHITE.mix(0.85).filled())
                    + Text::new(class.letter().to_string(), (-5, -9), font);
                chart.draw_series(std::iter::once(label))?;
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()?;
        for (i, line) in self.caption.iter().enumerate() {
            footer.draw(&Text::new(
                line.clone(),
                (14, 4 + 20 * i as i32),
                ("sans-serif", 14).into_font().color(&BLACK),
            ))?;
        }
        Ok(())
    }
}
