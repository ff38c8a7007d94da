//! PNG plots for reports: loss curves (Figs. 9–11), Pareto fronts (sweep)
//! and the gradient check's error-against-h curve. Drawn with plotters into
//! an in-memory RGB buffer (font: DejaVu Sans, embedded, so no system fonts
//! are needed), then written atomically through `Image::save_png`.

use crate::error::{ExperimentError, Result};
use geometry::image::Image;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

const W: u32 = 720;
const H: u32 = 440;
const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

/// One named series of (x, y) points.
#[derive(Default)]
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
    /// Palette index (default: the series' position).
    pub colour: Option<usize>,
    /// Drawn dashed (e.g. the f32 twin of an f64 curve).
    pub dashed: bool,
}

/// Axis scaling.
#[derive(Clone, Copy, PartialEq)]
pub enum Scale {
    Linear,
    Log,
}

/// A labelled point of a scatter plot; `front` ones are drawn filled and joined.
pub struct Labelled {
    pub label: String,
    pub x: f64,
    pub y: f64,
    pub front: bool,
}

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular())
            .unwrap_or_else(|_| panic!("the embedded DejaVu font parses"));
    });
}

/// Finite points only, and positive ones on log axes.
fn usable(p: (f64, f64), xs: Scale, ys: Scale) -> bool {
    p.0.is_finite() && p.1.is_finite() && (xs == Scale::Linear || p.0 > 0.0) && (ys == Scale::Linear || p.1 > 0.0)
}

fn range(vals: impl Iterator<Item = f64>, scale: Scale) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    match scale {
        Scale::Log => {
            let (lo, hi) = if hi <= lo { (lo / 2.0, hi * 2.0) } else { (lo, hi) };
            (lo / 1.3, hi * 1.3)
        }
        Scale::Linear => {
            let pad = if hi > lo { 0.05 * (hi - lo) } else { 0.5f64.max(lo.abs() * 0.05) };
            (lo - pad, hi + pad)
        }
    }
}

fn save(buf: &[u8], path: &Path) -> Result<()> {
    let data = buf.chunks(3).map(|p| [p[0] as f32 / 255.0, p[1] as f32 / 255.0, p[2] as f32 / 255.0, 1.0]).collect();
    Image { width: W, height: H, data }.save_png(path).map_err(ExperimentError::from)
}

/// A line plot of several series.
pub fn lines(path: &Path, title: &str, x_label: &str, y_label: &str, series: &[Series], y_scale: Scale) -> Result<()> {
    register_font();
    let pts = || series.iter().flat_map(|s| s.points.iter().copied()).filter(|&p| usable(p, Scale::Linear, y_scale));
    let (x0, x1) = range(pts().map(|p| p.0), Scale::Linear);
    let (y0, y1) = range(pts().map(|p| p.1), y_scale);
    let mut buf = vec![255u8; (W * H * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (W, H)).into_drawing_area();
        let mut b = ChartBuilder::on(&root);
        b.caption(title, ("sans-serif", 20)).margin(12).x_label_area_size(40).y_label_area_size(70);
        // The same drawing for a linear and a log y axis (two coordinate types).
        macro_rules! body {
            ($chart:expr) => {{
                let mut chart = $chart;
                chart
                    .configure_mesh()
                    .x_desc(x_label)
                    .y_desc(y_label)
                    .x_label_formatter(&|v| format!("{v:.0}"))
                    .label_style(("sans-serif", 13))
                    .draw()
                    .map_err(|e| ExperimentError::Plot(e.to_string()))?;
                for (i, s) in series.iter().enumerate() {
                    let c = PALETTE[i % PALETTE.len()];
                    let p: Vec<_> = s.points.iter().copied().filter(|&p| usable(p, Scale::Linear, y_scale)).collect();
                    chart
                        .draw_series(LineSeries::new(p, c.stroke_width(2)))
                        .map_err(|e| ExperimentError::Plot(e.to_string()))?
                        .label(s.name.clone())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
                }
                if series.len() > 1 {
                    chart
                        .configure_series_labels()
                        .background_style(WHITE.mix(0.85))
                        .border_style(BLACK)
                        .label_font(("sans-serif", 13))
                        .draw()
                        .map_err(|e| ExperimentError::Plot(e.to_string()))?;
                }
            }};
        }
        match y_scale {
            Scale::Linear => {
                body!(b.build_cartesian_2d(x0..x1, y0..y1).map_err(|e| ExperimentError::Plot(e.to_string()))?)
            }
            Scale::Log => {
                body!(b
                    .build_cartesian_2d(x0..x1, (y0..y1).log_scale())
                    .map_err(|e| ExperimentError::Plot(e.to_string()))?)
            }
        }
        root.present().map_err(|e| ExperimentError::Plot(e.to_string()))?;
    }
    save(&buf, path)
}

/// A log–log line plot with markers (the gradient check's V-curves).
pub fn loglog(path: &Path, title: &str, x_label: &str, y_label: &str, series: &[Series]) -> Result<()> {
    register_font();
    let pts = || series.iter().flat_map(|s| s.points.iter().copied()).filter(|&p| usable(p, Scale::Log, Scale::Log));
    let (x0, x1) = range(pts().map(|p| p.0), Scale::Log);
    let (y0, y1) = range(pts().map(|p| p.1), Scale::Log);
    let mut buf = vec![255u8; (W * H * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (W, H)).into_drawing_area();
        let err = |e: DrawingAreaErrorKind<_>| ExperimentError::Plot(e.to_string());
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .x_label_formatter(&|v| format!("{v:.0e}"))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(err)?;
        for (i, s) in series.iter().enumerate() {
            let c = PALETTE[s.colour.unwrap_or(i) % PALETTE.len()];
            let p: Vec<_> = s.points.iter().copied().filter(|&p| usable(p, Scale::Log, Scale::Log)).collect();
            let style = c.stroke_width(2);
            let drawn = if s.dashed {
                chart.draw_series(DashedLineSeries::new(p.clone(), 6, 4, style)).map_err(err)?
            } else {
                chart.draw_series(LineSeries::new(p.clone(), style)).map_err(err)?
            };
            let dashed = s.dashed;
            drawn.label(s.name.clone()).legend(move |(x, y)| {
                let end = if dashed { x + 8 } else { x + 18 };
                PathElement::new(vec![(x, y), (end, y)], c.stroke_width(2))
            });
            if s.dashed {
                chart.draw_series(p.into_iter().map(|q| Circle::new(q, 3, c.stroke_width(1)))).map_err(err)?;
            } else {
                chart.draw_series(p.into_iter().map(|q| Circle::new(q, 3, c.filled()))).map_err(err)?;
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
    }
    save(&buf, path)
}

/// Quality against time on a log time axis; front points filled, joined and labelled.
pub fn pareto(path: &Path, title: &str, x_label: &str, y_label: &str, points: &[Labelled]) -> Result<()> {
    register_font();
    let ok: Vec<&Labelled> = points.iter().filter(|p| usable((p.x, p.y), Scale::Log, Scale::Linear)).collect();
    let (x0, x1) = range(ok.iter().map(|p| p.x), Scale::Log);
    let x1 = x1 * 1.6; // room for the rightmost labels
    let (y0, y1) = range(ok.iter().map(|p| p.y), Scale::Linear);
    let mut buf = vec![255u8; (W * H * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (W, H)).into_drawing_area();
        let err = |e: DrawingAreaErrorKind<_>| ExperimentError::Plot(e.to_string());
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d((x0..x1).log_scale(), y0..y1)
            .map_err(err)?;
        chart.configure_mesh().x_desc(x_label).y_desc(y_label).label_style(("sans-serif", 13)).draw().map_err(err)?;
        let (blue, red) = (PALETTE[0], PALETTE[1]);
        chart
            .draw_series(ok.iter().filter(|p| !p.front).map(|p| Circle::new((p.x, p.y), 4, blue.stroke_width(1))))
            .map_err(err)?;
        let mut front: Vec<&&Labelled> = ok.iter().filter(|p| p.front).collect();
        front.sort_by(|a, b| a.x.total_cmp(&b.x));
        chart.draw_series(LineSeries::new(front.iter().map(|p| (p.x, p.y)), red.stroke_width(2))).map_err(err)?;
        for (k, p) in front.iter().enumerate() {
            // Labels alternate above and below the front so neighbours do not overlap.
            let dy = if k % 2 == 0 { -16 } else { 6 };
            let label: String = p.label.chars().take(34).collect();
            let marker = EmptyElement::at((p.x, p.y))
                + Circle::new((0, 0), 5, red.filled())
                + Text::new(label, (-20, dy), ("sans-serif", 11));
            chart.draw_series(std::iter::once(marker)).map_err(err)?;
        }
        root.present().map_err(err)?;
    }
    save(&buf, path)
}

/// Indices of the points no other point beats: at most the time and at
/// least the quality, better in one (time is minimised, quality maximised).
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<bool> {
    points
        .iter()
        .map(|&(t, q)| {
            t.is_finite()
                && q.is_finite()
                && !points
                    .iter()
                    .any(|&(t2, q2)| t2.is_finite() && q2.is_finite() && t2 <= t && q2 >= q && (t2 < t || q2 > q))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pareto_front_keeps_only_undominated_points() {
        let pts = [(1.0, 20.0), (2.0, 25.0), (3.0, 24.0), (0.5, 10.0), (2.0, 22.0), (f64::NAN, 30.0)];
        assert_eq!(pareto_front(&pts), vec![true, true, false, true, false, false]);
    }

    #[test]
    fn plots_are_written_as_pngs_of_the_stated_size() {
        let dir = std::env::temp_dir().join(format!("svrf-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let s = vec![
            Series {
                name: "a".into(),
                points: (1..50).map(|i| (i as f64, 1.0 / i as f64)).collect(),
                ..Default::default()
            },
            Series {
                name: "b".into(),
                points: vec![(1.0, f64::NAN), (2.0, 0.3), (3.0, 0.2)],
                dashed: true,
                ..Default::default()
            },
        ];
        lines(&dir.join("l.png"), "loss", "step", "loss", &s, Scale::Log).unwrap();
        lines(&dir.join("lin.png"), "loss", "step", "loss", &s, Scale::Linear).unwrap();
        loglog(&dir.join("v.png"), "V", "h", "error", &s).unwrap();
        let p = [
            Labelled { label: "x".into(), x: 1.0, y: 20.0, front: true },
            Labelled { label: "y".into(), x: 3.0, y: 18.0, front: false },
        ];
        pareto(&dir.join("p.png"), "pareto", "s", "dB", &p).unwrap();
        for f in ["l.png", "lin.png", "v.png", "p.png"] {
            let img = Image::load(&dir.join(f)).unwrap();
            assert_eq!((img.width, img.height), (W, H));
            // Something was drawn: not every pixel is white.
            assert!(img.data.iter().filter(|p| p[0] < 0.5).count() > 500, "{f} looks empty");
        }
        std::fs::remove_dir_all(&dir).ok();
    }
}
