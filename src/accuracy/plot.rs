//! The error-against-run-time plot of one environment: two log-log panels, relative RMSE of
//! the voxel light against the GPU bake time and against the texture-mode frame time, every
//! setting in grey (compressed ones as blue triangles), the Pareto frontier in red with each
//! of its points labelled by its setting. Drawn with plotters' bitmap backend and an embedded DejaVu Sans subset
//! (`src/accuracy/font/`, Bitstream Vera licence), so the pixels do not depend on the fonts
//! a machine has.

use std::sync::OnceLock;

use plotters::prelude::*;

use super::report::{method_label, pareto};
use super::Row;
use crate::error::{Error, Result};

const FONT: &[u8] = include_bytes!("font/DejaVuSans-subset.ttf");
const FAMILY: &str = "sans-serif";

/// Which run time a panel puts on its x axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cost {
    /// `Row::bake_ms`.
    Bake,
    /// `Row::frame_ms` (texture mode).
    Frame,
}

impl Cost {
    fn of(self, r: &Row) -> f64 {
        match self {
            Cost::Bake => r.bake_ms,
            Cost::Frame => r.frame_ms,
        }
    }

    fn axis(self) -> &'static str {
        match self {
            Cost::Bake => "GPU bake time (ms, log scale)",
            Cost::Frame => "frame time, texture mode (ms, log scale)",
        }
    }
}

/// A frontier point's label: bands (and the compression), directions, method (and window where
/// there is one).
fn label(r: &Row) -> String {
    let window = match r.window.name() {
        "none" => String::new(),
        w => format!(", {w}"),
    };
    let form = match r.compression {
        super::Compression::None => String::new(),
        super::Compression::Cpca => format!(" cpca {}x{}", r.clusters, r.weights),
    };
    format!(
        "{}b{form} {}d {}{window}",
        r.bands,
        r.directions,
        method_label(r.method, r.sweep_budget).to_lowercase()
    )
}

/// The rows of `env` a panel can place on log axes, and the indices of their frontier in
/// increasing cost.
fn frontier<'a>(rows: &'a [Row], env: &str, cost: Cost) -> (Vec<&'a Row>, Vec<usize>) {
    let sub: Vec<&Row> = rows
        .iter()
        .filter(|r| r.env == env && cost.of(r) > 0.0 && r.rel_rmse > 0.0)
        .collect();
    let pts: Vec<(f64, f64)> = sub.iter().map(|r| (cost.of(r), r.rel_rmse)).collect();
    let mut front = pareto(&pts);
    front.sort_by(|a, b| pts[*a].0.total_cmp(&pts[*b].0));
    (sub, front)
}

/// Whole decades around `lo ..= hi` (positive), at least one decade wide.
fn decades(lo: f64, hi: f64) -> (f64, f64) {
    let a = 10f64.powf(lo.log10().floor());
    let b = 10f64.powf(hi.log10().ceil());
    (a, if b > a { b } else { a * 10.0 })
}

fn plot_error(e: impl std::fmt::Display) -> Error {
    Error::Argument {
        field: "accuracy plot",
        value: e.to_string(),
        allowed: "a plot plotters can draw".into(),
    }
}

/// The plot of `env` as an RGB image of `width × height` pixels (two panels side by side).
pub fn plot(rows: &[Row], env: &str, width: u32, height: u32) -> Result<image::RgbImage> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED
        .get_or_init(|| plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok());
    if !ok {
        return Err(plot_error("the embedded font did not load"));
    }
    let mut buf = vec![255u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_error)?;
        let (left, right) = root.split_horizontally(width / 2);
        for (area, cost) in [(left, Cost::Bake), (right, Cost::Frame)] {
            panel(&area, rows, env, cost)?;
        }
        root.present().map_err(plot_error)?;
    }
    image::RgbImage::from_raw(width, height, buf)
        .ok_or_else(|| plot_error("the pixel buffer has the wrong size"))
}

fn panel(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    rows: &[Row],
    env: &str,
    cost: Cost,
) -> Result<()> {
    let (sub, front) = frontier(rows, env, cost);
    if sub.is_empty() {
        return Ok(());
    }
    let xs = sub.iter().map(|r| cost.of(r));
    let ys = sub.iter().map(|r| r.rel_rmse);
    let (x0, x1) = decades(
        xs.clone().fold(f64::MAX, f64::min),
        xs.fold(f64::MIN, f64::max),
    );
    let (y0, y1) = decades(
        ys.clone().fold(f64::MAX, f64::min),
        ys.fold(f64::MIN, f64::max),
    );
    let what = match cost {
        Cost::Bake => "against bake time",
        Cost::Frame => "against frame time",
    };
    let mut chart = ChartBuilder::on(area)
        .caption(
            format!("{env}: voxel-light error {what} ({} settings)", sub.len()),
            (FAMILY, 17),
        )
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
        .map_err(plot_error)?;
    chart
        .configure_mesh()
        .x_desc(cost.axis())
        .y_desc("relative RMSE of the voxel light (log scale)")
        .label_style((FAMILY, 12))
        .axis_desc_style((FAMILY, 13))
        .x_labels(6)
        .y_labels(6)
        .x_label_formatter(&|v| format!("{v}"))
        .y_label_formatter(&|v| format!("{v}"))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(plot_error)?;
    let grey = RGBColor(140, 140, 140);
    let red = RGBColor(200, 30, 20);
    let blue = RGBColor(40, 90, 200);
    let plain = |r: &&&Row| r.compression == super::Compression::None;
    chart
        .draw_series(
            sub.iter()
                .filter(plain)
                .map(|r| Circle::new((cost.of(r), r.rel_rmse), 2, grey.filled())),
        )
        .map_err(plot_error)?
        .label("setting (bands, directions, storage, coverage, method, window)")
        .legend(move |(x, y)| Circle::new((x, y), 3, grey.filled()));
    // Compressed settings, where the sweep has them: their own marker.
    if sub.iter().any(|r| !plain(&r)) {
        chart
            .draw_series(
                sub.iter()
                    .filter(|r| !plain(r))
                    .map(|r| TriangleMarker::new((cost.of(r), r.rel_rmse), 4, blue.filled())),
            )
            .map_err(plot_error)?
            .label("compressed setting (CPCA of those bands: clusters × weights)")
            .legend(move |(x, y)| TriangleMarker::new((x, y), 4, blue.filled()));
    }
    let line: Vec<(f64, f64)> = front
        .iter()
        .map(|i| (cost.of(sub[*i]), sub[*i].rel_rmse))
        .collect();
    chart
        .draw_series(LineSeries::new(line.clone(), red.stroke_width(2)))
        .map_err(plot_error)?
        .label("Pareto frontier (labels: bands, directions, method)")
        .legend(move |(x, y)| PathElement::new(vec![(x - 8, y), (x + 8, y)], red.stroke_width(2)));
    chart
        .draw_series(line.iter().map(|p| Circle::new(*p, 3, red.filled())))
        .map_err(plot_error)?;
    // Each label once, and none closer than about a fifth of a decade to one already drawn
    // (the frontier often steps between settings that differ only in storage or coverage).
    let mut placed: Vec<(f64, f64)> = vec![];
    let mut texts: Vec<String> = vec![];
    for i in &front {
        let r = sub[*i];
        let at = (cost.of(r).log10(), r.rel_rmse.log10());
        let text = label(r);
        let near = placed
            .iter()
            .any(|p| (p.0 - at.0).abs() < 0.2 && (p.1 - at.1).abs() < 0.12);
        if near || texts.contains(&text) {
            continue;
        }
        placed.push(at);
        chart
            .draw_series(std::iter::once(Text::new(
                text.clone(),
                (cost.of(r) * 1.06, r.rel_rmse * 1.04),
                (FAMILY, 10).into_font().color(&red),
            )))
            .map_err(plot_error)?;
        texts.push(text);
    }
    chart
        .configure_series_labels()
        .label_font((FAMILY, 11))
        .background_style(WHITE.mix(0.85))
        .border_style(grey)
        .position(SeriesLabelPosition::LowerLeft)
        .draw()
        .map_err(plot_error)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decades_enclose_the_data() {
        assert_eq!(decades(19.0, 4000.0), (10.0, 10000.0));
        assert_eq!(decades(0.0033, 0.36), (0.001, 1.0));
        assert_eq!(decades(100.0, 100.0), (100.0, 1000.0));
    }
}
