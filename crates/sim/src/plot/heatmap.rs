//! A labelled heatmap with the value written in every cell (the paper's Fig. 4 layout: rows are
//! modes, columns are scenarios). Colours are normalised per row, so the small differences between
//! scenarios are visible in rows whose values differ by an order of magnitude.

use super::{DrawResult, Figure, viridis};
use plotters::coord::Shift;
use plotters::prelude::*;

/// Heatmap data.
pub struct Heatmap {
    /// Title at the top.
    pub title: String,
    /// Caption lines at the bottom (model choices).
    pub caption: Vec<String>,
    /// Row labels (left).
    pub rows: Vec<String>,
    /// Column labels (top).
    pub cols: Vec<String>,
    /// `values[row][col]`.
    pub values: Vec<Vec<f64>>,
    /// Decimal places written in the cells.
    pub decimals: usize,
}

const LEFT: i32 = 190;
const TOP: i32 = 70;
const CELL_W: i32 = 64;
const CELL_H: i32 = 42;

impl Figure for Heatmap {
    fn size(&self) -> (u32, u32) {
        let w = LEFT + CELL_W * self.cols.len() as i32 + 30;
        let h = TOP + CELL_H * self.rows.len() as i32 + 30 + 18 * self.caption.len() as i32;
        (w.max(600) as u32, h as u32)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        root.fill(&WHITE)?;
        let title = ("sans-serif", 20).into_font().color(&BLACK);
        root.draw(&Text::new(self.title.clone(), (10, 10), title))?;
        let label = ("sans-serif", 13).into_font().color(&BLACK);
        for (j, c) in self.cols.iter().enumerate() {
            let x = LEFT + CELL_W * j as i32 + CELL_W / 2 - 4 * c.len() as i32;
            root.draw(&Text::new(c.clone(), (x, TOP - 22), label.clone()))?;
        }
        for (i, row) in self.values.iter().enumerate() {
            let y0 = TOP + CELL_H * i as i32;
            root.draw(&Text::new(
                self.rows[i].clone(),
                (8, y0 + CELL_H / 2 - 7),
                label.clone(),
            ))?;
            let finite: Vec<f64> = row.iter().copied().filter(|v| v.is_finite()).collect();
            let lo = finite.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = finite.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            for (j, &v) in row.iter().enumerate() {
                let x0 = LEFT + CELL_W * j as i32;
                let t = if hi > lo { (v - lo) / (hi - lo) } else { 0.5 };
                let color = viridis(t);
                root.draw(&Rectangle::new(
                    [(x0, y0), (x0 + CELL_W - 1, y0 + CELL_H - 1)],
                    color.filled(),
                ))?;
                let text = if v.is_finite() {
                    format!("{v:.*}", self.decimals)
                } else {
                    "–".into()
                };
                let fg = if t > 0.6 { BLACK } else { WHITE };
                let font = ("sans-serif", 13).into_font().color(&fg);
                let tx = x0 + CELL_W / 2 - 4 * text.len() as i32;
                root.draw(&Text::new(text, (tx, y0 + CELL_H / 2 - 7), font))?;
            }
        }
        let small = ("sans-serif", 12).into_font().color(&RGBColor(60, 60, 60));
        let y_cap = TOP + CELL_H * self.rows.len() as i32 + 14;
        for (k, line) in self.caption.iter().enumerate() {
            root.draw(&Text::new(
                line.clone(),
                (10, y_cap + 18 * k as i32),
                small.clone(),
            ))?;
        }
        Ok(())
    }
}
