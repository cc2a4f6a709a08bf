//! The benchmark's charts (plotters, SVG and PNG): time against error per technique with the
//! Pareto front marked, and the stability charts.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::Row;
use texmap::{Error, Result};

const SIZE: (u32, u32) = (900, 620);

type Point = (f64, f64, String);

fn err<E: std::fmt::Debug>(e: E) -> Error {
    Error::Invalid(format!("chart: {e:?}"))
}

/// Points not dominated in (time, error): sorted by time, each lower in error than all before.
fn pareto(points: &[Point]) -> Vec<Point> {
    let mut sorted: Vec<Point> = points.to_vec();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let mut front: Vec<Point> = Vec::new();
    for p in sorted {
        if front.last().is_none_or(|q| p.1 < q.1) {
            front.push(p);
        }
    }
    front
}

fn range(v: impl Iterator<Item = f64> + Clone, log: bool) -> (f64, f64) {
    let lo = v.clone().fold(f64::INFINITY, f64::min);
    let hi = v.fold(f64::NEG_INFINITY, f64::max);
    if !lo.is_finite() || !hi.is_finite() {
        return (if log { 1e-4 } else { 0.0 }, 1.0);
    }
    if log {
        (lo.max(1e-5) / 1.5, hi.max(1e-5) * 1.5)
    } else {
        let pad = ((hi - lo) * 0.08).max(1e-6);
        (
            (lo - pad)
                .min(0.0)
                .max(if lo >= 0.0 { 0.0 } else { f64::NEG_INFINITY }),
            hi + pad,
        )
    }
}

fn scatter<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    pts: &[Point],
    metric: &str,
    xdesc: &str,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(err)?;
    let front = pareto(pts);
    let (x0, x1) = range(pts.iter().map(|p| p.0), false);
    // A log error axis only when the errors span more than a decade (else it has no labels).
    let lo = pts.iter().map(|p| p.1).fold(f64::INFINITY, f64::min).max(1e-5);
    let hi = pts.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
    let ylog = hi / lo > 10.0;
    let (y0, y1) = range(pts.iter().map(|p| if ylog { p.1.max(1e-5) } else { p.1 }), ylog);
    let y = |v: f64| if ylog { v.max(1e-5) } else { v };
    macro_rules! body {
        ($chart:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .x_desc(xdesc)
                .y_desc(if ylog {
                    format!("{metric} (log)")
                } else {
                    metric.to_string()
                })
                .draw()
                .map_err(err)?;
            chart
                .draw_series(
                    pts.iter()
                        .map(|p| Circle::new((p.0, y(p.1)), 4, BLUE.mix(0.6).filled())),
                )
                .map_err(err)?;
            chart
                .draw_series(LineSeries::new(
                    front.iter().map(|p| (p.0, y(p.1))),
                    RED.stroke_width(2),
                ))
                .map_err(err)?
                .label("Pareto front")
                .legend(|(x, yy)| PathElement::new(vec![(x, yy), (x + 20, yy)], RED));
            chart
                .draw_series(front.iter().map(|p| {
                    Text::new(
                        p.2.clone(),
                        (p.0, y(p.1)),
                        ("sans-serif", 12).into_font().color(&BLACK),
                    )
                }))
                .map_err(err)?;
            chart
                .configure_series_labels()
                .border_style(BLACK)
                .background_style(WHITE.mix(0.8))
                .draw()
                .map_err(err)?;
        }};
    }
    let builder = || {
        let mut b = ChartBuilder::on(&root);
        b.caption(title, ("sans-serif", 18))
            .margin(14)
            .x_label_area_size(44)
            .y_label_area_size(70);
        b
    };
    if ylog {
        body!(builder()
            .build_cartesian_2d(x0..x1, (y0..y1).log_scale())
            .map_err(err)?)
    } else {
        body!(builder().build_cartesian_2d(x0..x1, y0..y1).map_err(err)?)
    }
    root.present().map_err(err)
}

/// One line per series over x.
fn lines<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    series: &[(String, Vec<(f64, f64)>)],
    xdesc: &str,
    ydesc: &str,
    xlog: bool,
    ylog: bool,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(err)?;
    let all = || series.iter().flat_map(|s| s.1.iter());
    let (x0, x1) = range(all().map(|p| p.0), xlog);
    let (y0, y1) = range(all().map(|p| if ylog { p.1.max(1e-5) } else { p.1 }), ylog);
    let palette = [&RED, &BLUE, &GREEN, &MAGENTA, &CYAN, &BLACK];
    macro_rules! body {
        ($chart:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .x_desc(xdesc)
                .y_desc(ydesc)
                .draw()
                .map_err(err)?;
            for (i, (name, pts)) in series.iter().enumerate() {
                let color = palette[i % palette.len()];
                let pts: Vec<(f64, f64)> = pts
                    .iter()
                    .map(|p| (p.0, if ylog { p.1.max(1e-5) } else { p.1 }))
                    .collect();
                chart
                    .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
                    .map_err(err)?
                    .label(name.clone())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
                chart
                    .draw_series(pts.into_iter().map(|p| Circle::new(p, 3, color.filled())))
                    .map_err(err)?;
            }
            chart
                .configure_series_labels()
                .border_style(BLACK)
                .background_style(WHITE.mix(0.8))
                .draw()
                .map_err(err)?;
        }};
    }
    let builder = || {
        let mut b = ChartBuilder::on(&root);
        b.caption(title, ("sans-serif", 18))
            .margin(14)
            .x_label_area_size(44)
            .y_label_area_size(70);
        b
    };
    match (xlog, ylog) {
        (true, true) => body!(builder()
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(err)?),
        (true, false) => body!(builder()
            .build_cartesian_2d((x0..x1).log_scale(), y0..y1)
            .map_err(err)?),
        (false, true) => body!(builder()
            .build_cartesian_2d(x0..x1, (y0..y1).log_scale())
            .map_err(err)?),
        (false, false) => body!(builder().build_cartesian_2d(x0..x1, y0..y1).map_err(err)?),
    }
    root.present().map_err(err)
}

/// Writes every chart as SVG and PNG into `out/charts/`.
pub fn write_all(out: &Path, rows: &[Row], machine: &str) -> Result<()> {
    let dir = out.join("charts");
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    let by = |t: &str| rows.iter().filter(|r| r.technique == t).collect::<Vec<_>>();
    for tech in [
        "shadows",
        "reflections",
        "accumulation",
        "bump",
        "lightmap",
        "alpha-mips",
        "parallax",
        "ibl",
        "skinning",
        "cascades",
        "aa-edges",
        "aa-foliage",
    ] {
        let rs = by(tech);
        if rs.is_empty() {
            continue;
        }
        // Light maps cost at bake time: their x axis is the bake's wall time.
        let x = |r: &Row| if tech == "lightmap" { r.wall_med } else { r.gpu_med };
        let pts: Vec<Point> = rs
            .iter()
            .filter(|r| x(r).is_finite() && r.error.is_finite())
            .map(|r| (x(r), r.error, r.config.clone()))
            .collect();
        let metric = rs[0].metric.clone();
        let title = format!("{tech}: time vs error — {machine}");
        let xdesc = match tech {
            "accumulation" => "GPU ms per accumulated image (median)",
            "lightmap" => "bake wall ms (CPU, all cores)",
            _ => "GPU ms per frame (median)",
        };
        let svg = dir.join(format!("{tech}.svg"));
        scatter(
            SVGBackend::new(&svg, SIZE).into_drawing_area(),
            &title,
            &pts,
            &metric,
            xdesc,
        )?;
        let png = dir.join(format!("{tech}.png"));
        scatter(
            BitMapBackend::new(&png, SIZE).into_drawing_area(),
            &title,
            &pts,
            &metric,
            xdesc,
        )?;
    }
    // Stability: false shadows against light elevation per bias mode.
    let mut stab: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for r in by("bias-stability") {
        let Some((mode, e)) = r.config.rsplit_once('-') else {
            continue;
        };
        let Ok(e) = e.parse::<f64>() else { continue };
        match stab.iter_mut().find(|s| s.0 == mode) {
            Some(s) => s.1.push((e, r.error)),
            None => stab.push((mode.to_string(), vec![(e, r.error)])),
        }
    }
    sort_series(&mut stab);
    if !stab.is_empty() {
        let title = format!("false shadowing (PCF 5x5) vs light elevation — {machine}");
        let svg = dir.join("bias-stability.svg");
        lines(
            SVGBackend::new(&svg, SIZE).into_drawing_area(),
            &title,
            &stab,
            "light elevation (degrees)",
            "mean false shadowing",
            false,
            false,
        )?;
        let png = dir.join("bias-stability.png");
        lines(
            BitMapBackend::new(&png, SIZE).into_drawing_area(),
            &title,
            &stab,
            "light elevation (degrees)",
            "mean false shadowing",
            false,
            false,
        )?;
    }
    // Accumulation: error vs N per format (precision) and per pattern (edge RMSE).
    for (tech, file, ydesc) in [
        (
            "accumulation-precision",
            "accumulation-precision",
            "max error, 8-bit codes (log)",
        ),
        ("accumulation", "accumulation-convergence", "edge RMSE (log)"),
    ] {
        let mut series: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
        for r in by(tech) {
            let Some((n, name)) = split_count(&r.config) else {
                continue;
            };
            match series.iter_mut().find(|s| s.0 == name) {
                Some(s) => s.1.push((n, r.error)),
                None => series.push((name, vec![(n, r.error)])),
            }
        }
        sort_series(&mut series);
        if series.is_empty() {
            continue;
        }
        let title = format!("{file}: error vs N — {machine}");
        let svg = dir.join(format!("{file}.svg"));
        lines(
            SVGBackend::new(&svg, SIZE).into_drawing_area(),
            &title,
            &series,
            "N (log)",
            ydesc,
            true,
            true,
        )?;
        let png = dir.join(format!("{file}.png"));
        lines(
            BitMapBackend::new(&png, SIZE).into_drawing_area(),
            &title,
            &series,
            "N (log)",
            ydesc,
            true,
            true,
        )?;
    }
    Ok(())
}

/// "256-halton" → (256, "halton"); "rgba16f-256" → (256, "rgba16f").
fn split_count(config: &str) -> Option<(f64, String)> {
    let (a, b) = config.split_once('-')?;
    if let Ok(n) = a.parse::<f64>() {
        return Some((n, b.to_string()));
    }
    let (name, n) = config.rsplit_once('-')?;
    Some((n.parse().ok()?, name.to_string()))
}

fn sort_series(s: &mut [(String, Vec<(f64, f64)>)]) {
    for (_, pts) in s.iter_mut() {
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
}
