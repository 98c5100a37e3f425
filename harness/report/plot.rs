//! Success-rate plots as SVG (plotters; SVG needs no fonts, so it works offline): success against
//! one swept parameter, each series a line with a shaded 95% Wilson band on a numeric axis, or
//! points with CI whiskers on a categorical one.

use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use crate::report::compare::Rate;

#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("cannot draw the plot of `{key}`: {message}")]
    Draw { key: String, message: String },
}

/// Where a point sits on the x axis.
#[derive(Debug, Clone, PartialEq)]
pub enum X {
    Number(f64),
    Category(String),
}

/// One line of the plot: the points that differ only in the plotted parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// The other swept values it holds fixed (the legend), empty when nothing else is swept.
    pub name: String,
    pub points: Vec<(X, Rate)>,
}

/// Okabe–Ito: tells series apart for colour-blind readers too.
const COLOURS: [RGBColor; 7] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
];

/// The x axis: numbers as they are, or categories at 1..=n (in order of first appearance), where
/// several series sit side by side so that their whiskers do not overlap.
struct Axis {
    numeric: bool,
    categories: Vec<String>,
    series: usize,
}

impl Axis {
    fn of(series: &[Series]) -> Self {
        let numeric = series.iter().flat_map(|s| &s.points).all(|(x, _)| matches!(x, X::Number(_)));
        let mut categories: Vec<String> = Vec::new();
        for (x, _) in series.iter().flat_map(|s| &s.points) {
            let text = match x {
                X::Number(v) => v.to_string(),
                X::Category(c) => c.clone(),
            };
            if !categories.contains(&text) {
                categories.push(text);
            }
        }
        Self { numeric, categories, series: series.len() }
    }

    /// Where the point `x` of series `si` is drawn.
    fn at(&self, x: &X, si: usize) -> f64 {
        let spread = 0.3 / self.series.max(1) as f64;
        let offset = (si as f64 - (self.series as f64 - 1.0) / 2.0) * spread;
        let slot = |text: &str| self.categories.iter().position(|c| c == text).unwrap_or(0) as f64 + 1.0 + offset;
        match x {
            X::Number(v) if self.numeric => *v,
            X::Number(v) => slot(&v.to_string()),
            X::Category(c) => slot(c),
        }
    }

    /// The axis's range: the points' with a margin, or room around the categories, where the
    /// axis's unit ticks land on them.
    fn range(&self, series: &[Series]) -> (f64, f64) {
        if !self.numeric {
            return (0.0, self.categories.len() as f64 + 1.0);
        }
        let xs = series.iter().enumerate().flat_map(|(si, s)| s.points.iter().map(move |(x, _)| self.at(x, si)));
        let (lo, hi) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
        let pad = if hi > lo { (hi - lo) * 0.05 } else { 1.0 };
        (lo - pad, hi + pad)
    }

    /// The tick label at `x`: the number, or the category sitting there.
    fn label(&self, x: &f64) -> String {
        if self.numeric {
            format!("{x}")
        } else if (x - x.round()).abs() < 1e-9 && *x >= 1.0 {
            self.categories.get(x.round() as usize - 1).cloned().unwrap_or_default()
        } else {
            String::new()
        }
    }

    /// The plot's width: room for every category's label.
    fn width(&self) -> u32 {
        if self.numeric {
            900
        } else {
            (120 * self.categories.len() as u32 + 160).max(900)
        }
    }
}

pub(crate) type Chart<'a, 'b> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The legend of the labelled series, boxed on white at `position`.
pub(crate) fn draw_legend<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    position: SeriesLabelPosition,
) -> Result<(), DrawingAreaErrorKind<std::io::Error>> {
    chart.configure_series_labels().position(position).background_style(WHITE.mix(0.85)).border_style(BLACK).draw()
}

/// The SVG text of success (%) against `key`: numeric when every x is a number, else categorical
/// (categories in order of first appearance).
pub fn success_plot_svg(key: &str, series: &[Series]) -> Result<String, PlotError> {
    let err = |e: &dyn std::fmt::Display| PlotError::Draw { key: key.to_string(), message: e.to_string() };
    let axis = Axis::of(series);
    let (lo, hi) = axis.range(series);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (axis.width(), 540)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(format!("success vs {key} (95% Wilson CI)"), ("sans-serif", 22))
            .margin(20)
            .x_label_area_size(50)
            .y_label_area_size(60)
            .build_cartesian_2d(lo..hi, 0f64..100f64)
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc(key)
            .y_desc("success (%)")
            .x_labels(if axis.numeric { 10 } else { axis.categories.len() + 2 })
            .max_light_lines(2)
            .x_label_formatter(&|x| axis.label(x))
            .draw()
            .map_err(|e| err(&e))?;
        for (si, s) in series.iter().enumerate() {
            draw_series(&mut chart, &axis, si, s).map_err(|e| err(&e))?;
        }
        if series.iter().any(|s| !s.name.is_empty()) {
            draw_legend(&mut chart, SeriesLabelPosition::LowerLeft).map_err(|e| err(&e))?;
        }
        root.present().map_err(|e| err(&e))?;
    }
    Ok(svg)
}

/// Series `si`: a line in a shaded band on a numeric axis, whiskers on a categorical one; a
/// point at each rate, and a legend entry when it has a name.
fn draw_series(chart: &mut Chart<'_, '_>, axis: &Axis, si: usize, s: &Series) -> Result<(), DrawingAreaErrorKind<std::io::Error>> {
    let colour = COLOURS[si % COLOURS.len()];
    let mut pts: Vec<(f64, Rate)> = s.points.iter().map(|(x, r)| (axis.at(x, si), *r)).collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let centre: Vec<(f64, f64)> = pts.iter().map(|(x, r)| (*x, 100.0 * r.rate)).collect();
    if axis.numeric {
        let band: Vec<(f64, f64)> =
            pts.iter().map(|(x, r)| (*x, 100.0 * r.ci_high)).chain(pts.iter().rev().map(|(x, r)| (*x, 100.0 * r.ci_low))).collect();
        chart.draw_series(std::iter::once(Polygon::new(band, colour.mix(0.18))))?;
        let line = chart.draw_series(LineSeries::new(centre.clone(), colour.stroke_width(2)))?;
        if !s.name.is_empty() {
            line.label(s.name.clone()).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2)));
        }
    } else {
        let whiskers = chart.draw_series(
            pts.iter().map(|(x, r)| PathElement::new(vec![(*x, 100.0 * r.ci_low), (*x, 100.0 * r.ci_high)], colour.stroke_width(2))),
        )?;
        if !s.name.is_empty() {
            whiskers.label(s.name.clone()).legend(move |(x, y)| Circle::new((x + 10, y), 4, colour.filled()));
        }
    }
    chart.draw_series(centre.iter().map(|&p| Circle::new(p, 4, colour.filled())))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series(name: &str, xs: &[X], k: &[u64]) -> Series {
        Series { name: name.into(), points: xs.iter().cloned().zip(k.iter().map(|&k| Rate::new(k, 10))).collect() }
    }

    #[test]
    fn a_numeric_axis_draws_a_line_over_a_shaded_band() {
        let xs = [X::Number(0.0), X::Number(2.0), X::Number(8.0)];
        let svg = success_plot_svg("run.model.sigma", &[series("", &xs, &[10, 7, 1])]).unwrap();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"), "{svg}");
        // The band: one translucent polygon, its upper edge through the CIs' tops.
        assert_eq!(svg.matches("<polygon").count(), 1, "{svg}");
        assert!(svg.contains("opacity=\"0.18"), "{svg}");
        assert!(svg.contains("<polyline"), "{svg}");
        assert!(svg.contains("success vs run.model.sigma"), "{svg}");
        assert_eq!(svg.matches("<circle").count(), 3);
    }

    #[test]
    fn a_categorical_axis_draws_whiskers_and_names_the_categories() {
        let xs = [X::Category("full".into()), X::Category("no-hma".into())];
        let svg = success_plot_svg("variant", &[series("beta=0.1", &xs, &[9, 6]), series("beta=1", &xs, &[8, 4])]).unwrap();
        assert!(!svg.contains("<polygon"), "no band on a categorical axis");
        assert!(svg.contains("\nfull\n</text>") && svg.contains("\nno-hma\n</text>"), "{svg}");
        // The legend names both series.
        assert!(svg.contains("\nbeta=0.1\n</text>") && svg.contains("\nbeta=1\n</text>"), "{svg}");
        // 4 points and 2 legend markers.
        assert_eq!(svg.matches("<circle").count(), 6);
    }
}
