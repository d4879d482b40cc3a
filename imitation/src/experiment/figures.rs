//! Every figure dexlfd draws, with `plotters`: learning curves of a run, mean ± std (or
//! median/IQR) bands of a comparison, dataset histograms, and demo sets side by side (thesis
//! Fig. 4.6). A figure is written as PNG or SVG by the path's extension, with a title, axis
//! labels, ticks, a legend and light grid lines.
//!
//! Text is drawn with DejaVu Sans: `make setup` installs Debian's `fonts-dejavu-core` where it
//! is missing; `DEXLFD_FONT=/path/to/font.ttf` picks another TrueType font.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;

/// A chart with f64 axes.
type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Why a figure could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    #[error("{path}: {message}")]
    Draw { path: PathBuf, message: String },
    #[error("no font for figures: {0}")]
    Font(String),
}

/// Where DejaVu Sans lives on Debian/Ubuntu, Fedora and Arch, and with Homebrew.
const FONT_PATHS: [&str; 5] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu-sans-fonts/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/opt/homebrew/share/fonts/DejaVuSans.ttf",
];

const FAMILY: &str = "sans-serif";

/// Registers the font once for the process.
fn ensure_font() -> Result<(), FigureError> {
    static FONT: OnceLock<Result<(), String>> = OnceLock::new();
    FONT.get_or_init(|| {
        let candidates: Vec<PathBuf> = match std::env::var_os("DEXLFD_FONT") {
            Some(p) => vec![PathBuf::from(p)],
            None => FONT_PATHS.iter().map(PathBuf::from).collect(),
        };
        let Some(path) = candidates.iter().find(|p| p.is_file()) else {
            return Err(format!(
                "none of {} exists (install fonts-dejavu-core: `make setup` does, or set DEXLFD_FONT to a .ttf file)",
                candidates
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        };
        let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
        // plotters keeps a registered font for the life of the process.
        let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        for style in [FontStyle::Normal, FontStyle::Bold] {
            plotters::style::register_font(FAMILY, style, bytes)
                .map_err(|_| format!("{}: not a TrueType font", path.display()))?;
        }
        Ok(())
    })
    .clone()
    .map_err(FigureError::Font)
}

/// The tab10 colours (matplotlib's default cycle).
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

fn colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// Tick labels: short, without trailing zeros; thousands as `12k`, millions as `1.2M`.
pub fn tick(v: f64) -> String {
    let a = v.abs();
    let trim = |s: String| {
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    };
    if a >= 1e6 {
        format!("{}M", trim(format!("{:.2}", v / 1e6)))
    } else if a >= 1e4 {
        format!("{}k", trim(format!("{:.1}", v / 1e3)))
    } else if a >= 100.0 || a == 0.0 {
        format!("{v:.0}")
    } else if a >= 1.0 {
        trim(format!("{v:.2}"))
    } else if a >= 1e-3 {
        trim(format!("{v:.3}"))
    } else {
        format!("{v:.1e}")
    }
}

/// Title, axis labels and y range of a chart.
#[derive(Debug, Clone)]
pub struct Axes {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    /// Fixed y range (e.g. `(0, 1)` for success rates); `None`: the data's.
    pub y_range: Option<(f64, f64)>,
}

/// A named line.
#[derive(Debug, Clone)]
pub struct Line {
    pub name: String,
    pub points: Vec<(f64, f64)>,
}

/// A named line with a band: `(x, centre, low, high)` per point.
#[derive(Debug, Clone)]
pub struct Band {
    pub name: String,
    pub points: Vec<(f64, f64, f64, f64)>,
}

/// One histogram panel: `edges.len() == counts.len() + 1`.
#[derive(Debug, Clone)]
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub edges: Vec<f64>,
    pub counts: Vec<usize>,
}

fn draw_err(path: &Path, e: impl std::fmt::Display) -> FigureError {
    FigureError::Draw {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// A figure drawn onto any plotters backend.
trait Figure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>;
}

/// Writes `fig` to `path` as PNG or SVG (by the extension) at `size` pixels.
fn save(path: &Path, size: (u32, u32), fig: &impl Figure) -> Result<(), FigureError> {
    ensure_font()?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| draw_err(path, e))?;
    }
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("svg") => {
            let root = SVGBackend::new(path, size).into_drawing_area();
            fig.draw(&root).map_err(|e| draw_err(path, e))?;
            root.present().map_err(|e| draw_err(path, e))
        }
        Some("png") => {
            let root = BitMapBackend::new(path, size).into_drawing_area();
            fig.draw(&root).map_err(|e| draw_err(path, e))?;
            root.present().map_err(|e| draw_err(path, e))
        }
        _ => Err(draw_err(path, "a figure is written as .png or .svg")),
    }
}

/// The x and y extent of some points, padded; `y_range` wins for y.
fn extent(
    xs: impl Iterator<Item = f64> + Clone,
    ys: impl Iterator<Item = f64>,
    y_range: Option<(f64, f64)>,
) -> ((f64, f64), (f64, f64)) {
    let finite = |v: &f64| v.is_finite();
    let (x0, x1) = xs
        .filter(finite)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    let (x0, x1) = if x0.is_finite() {
        if x1 > x0 {
            (x0, x1)
        } else {
            (x0 - 0.5, x0 + 0.5)
        }
    } else {
        (0.0, 1.0)
    };
    let y = y_range.unwrap_or_else(|| {
        let (y0, y1) = ys
            .filter(finite)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
        if !y0.is_finite() {
            (0.0, 1.0)
        } else if y1 > y0 {
            let pad = 0.05 * (y1 - y0);
            (y0 - pad, y1 + pad)
        } else {
            (y0 - 0.5, y0 + 0.5)
        }
    });
    ((x0, x1), y)
}

fn e2s(e: impl std::fmt::Display) -> String {
    e.to_string()
}

/// Ticks, tick labels, axis titles and light grid lines of a chart (`x_desc` `None`: no x
/// ticks, as under bars).
fn draw_mesh<'a, DB: DrawingBackend + 'a>(
    c: &mut Chart<'a, DB>,
    x_desc: Option<&str>,
    y_desc: &str,
    labels: usize,
    size: u32,
) -> Result<(), String> {
    let mut mesh = c.configure_mesh();
    match x_desc {
        Some(x) => mesh.x_desc(x).x_labels(labels),
        None => mesh.disable_x_mesh().x_labels(0),
    };
    mesh.y_desc(y_desc)
        .y_labels(labels)
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .label_style((FAMILY, size))
        .axis_desc_style((FAMILY, size + 2))
        .bold_line_style(BLACK.mix(0.10))
        .light_line_style(BLACK.mix(0.04))
        .draw()
        .map_err(e2s)
}

/// The font size for a caption of `title` on a figure `width` pixels wide: `largest`, or
/// smaller for a title that would not fit within the margins (a sans-serif character is about
/// 0.55 of the font size wide), but not below 11.
fn caption_size(title: &str, width: u32, largest: f64) -> f64 {
    let fits = (width as f64 - 28.0) / (0.55 * title.chars().count().max(1) as f64);
    largest.min(fits).max(11.0)
}

/// The chart frame shared by the line and band figures.
fn chart<'a, DB: DrawingBackend + 'a>(
    root: &'a DrawingArea<DB, Shift>,
    axes: &Axes,
    (x, y): ((f64, f64), (f64, f64)),
) -> Result<Chart<'a, DB>, String> {
    root.fill(&WHITE).map_err(e2s)?;
    let size = caption_size(&axes.title, root.dim_in_pixel().0, 20.0);
    let mut c = ChartBuilder::on(root)
        .caption(&axes.title, (FAMILY, size))
        .margin(14)
        .x_label_area_size(48)
        .y_label_area_size(62)
        .build_cartesian_2d(x.0..x.1, y.0..y.1)
        .map_err(e2s)?;
    draw_mesh(&mut c, Some(&axes.x_label), &axes.y_label, 8, 14)?;
    Ok(c)
}

/// The legend of the labelled series, in a light box at `at`.
fn legend<'a, DB: DrawingBackend + 'a>(
    c: &mut Chart<'a, DB>,
    at: SeriesLabelPosition,
    size: u32,
) -> Result<(), String> {
    c.configure_series_labels()
        .position(at)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.3))
        .label_font((FAMILY, size))
        .draw()
        .map_err(e2s)
}

struct Lines<'a>(&'a Axes, &'a [Line]);

impl Figure for Lines<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let (axes, lines) = (self.0, self.1);
        let pts = || lines.iter().flat_map(|l| l.points.iter());
        let ext = extent(pts().map(|p| p.0), pts().map(|p| p.1), axes.y_range);
        let mut c = chart(root, axes, ext)?;
        for (i, l) in lines.iter().enumerate() {
            let col = colour(i);
            c.draw_series(LineSeries::new(
                l.points.iter().copied(),
                col.stroke_width(2),
            ))
            .map_err(e2s)?
            .label(&l.name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], col.stroke_width(2)));
            if l.points.len() <= 60 {
                c.draw_series(l.points.iter().map(|&p| Circle::new(p, 3, col.filled())))
                    .map_err(e2s)?;
            }
        }
        legend(&mut c, SeriesLabelPosition::UpperLeft, 14)
    }
}

struct Bands<'a>(&'a Axes, &'a [Band]);

impl Figure for Bands<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let (axes, bands) = (self.0, self.1);
        let pts = || bands.iter().flat_map(|b| b.points.iter());
        let ext = extent(
            pts().map(|p| p.0),
            pts().flat_map(|p| [p.2, p.3]),
            axes.y_range,
        );
        let mut c = chart(root, axes, ext)?;
        for (i, b) in bands.iter().enumerate() {
            let col = colour(i);
            let outline: Vec<(f64, f64)> = b
                .points
                .iter()
                .map(|p| (p.0, p.3))
                .chain(b.points.iter().rev().map(|p| (p.0, p.2)))
                .collect();
            if outline.len() >= 3 {
                c.draw_series(std::iter::once(Polygon::new(
                    outline,
                    col.mix(0.18).filled(),
                )))
                .map_err(e2s)?;
            }
            c.draw_series(LineSeries::new(
                b.points.iter().map(|p| (p.0, p.1)),
                col.stroke_width(2),
            ))
            .map_err(e2s)?
            .label(&b.name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], col.stroke_width(2)));
        }
        legend(&mut c, SeriesLabelPosition::UpperLeft, 14)
    }
}

struct Histograms<'a>(&'a [Panel]);

impl Figure for Histograms<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(e2s)?;
        let areas = root.split_evenly((1, self.0.len().max(1)));
        for (i, (p, area)) in self.0.iter().zip(&areas).enumerate() {
            let col = colour(i);
            let lo = p.edges.first().copied().unwrap_or(0.0);
            let mut hi = p.edges.last().copied().unwrap_or(1.0);
            if hi <= lo {
                hi = lo + 1.0;
            }
            let top = p.counts.iter().copied().max().unwrap_or(0).max(1) as f64 * 1.08;
            let size = caption_size(&p.title, area.dim_in_pixel().0, 18.0);
            let mut c = ChartBuilder::on(area)
                .caption(&p.title, (FAMILY, size))
                .margin(14)
                .x_label_area_size(46)
                .y_label_area_size(56)
                .build_cartesian_2d(lo..hi, 0.0..top)
                .map_err(e2s)?;
            draw_mesh(&mut c, Some(&p.x_label), "episodes", 6, 13)?;
            // Filled bars, then a white outline so that neighbours stay apart.
            for style in [col.mix(0.85).filled(), WHITE.stroke_width(1)] {
                c.draw_series(p.counts.iter().enumerate().filter(|(_, &n)| n > 0).map(
                    |(k, &n)| {
                        Rectangle::new([(p.edges[k], 0.0), (p.edges[k + 1], n as f64)], style)
                    },
                ))
                .map_err(e2s)?;
            }
        }
        Ok(())
    }
}

struct DemoSets<'a> {
    edges: &'a [f64],
    shares: &'a [(String, Vec<f64>)],
    returns: &'a [(String, f64, f64)],
}

impl Figure for DemoSets<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(e2s)?;
        let (left, right) = root.split_horizontally(root.dim_in_pixel().0 * 11 / 20);
        // Left: the share of each set's episodes per goal-distance bin, as steps.
        let lo = self.edges.first().copied().unwrap_or(0.0);
        let hi = self.edges.last().copied().unwrap_or(1.0).max(lo + 1e-9);
        let top = self
            .shares
            .iter()
            .flat_map(|(_, v)| v.iter().copied())
            .fold(0.0, f64::max)
            .max(1e-9)
            * 1.1;
        let axes = Axes {
            title: "goal distance d(g_init, g_o)".into(),
            x_label: "d(g_init, g_o)".into(),
            y_label: "share of episodes per bin".into(),
            y_range: Some((0.0, top)),
        };
        let mut c = chart(&left, &axes, ((lo, hi), (0.0, top)))?;
        for (i, (name, v)) in self.shares.iter().enumerate() {
            let col = colour(i);
            let mut steps = vec![(lo, 0.0)];
            for (k, &s) in v.iter().enumerate() {
                steps.push((self.edges[k], s));
                steps.push((self.edges[k + 1], s));
            }
            steps.push((hi, 0.0));
            c.draw_series(LineSeries::new(steps, col.stroke_width(2)))
                .map_err(e2s)?
                .label(name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 22, y)], col.stroke_width(2))
                });
        }
        legend(&mut c, SeriesLabelPosition::UpperRight, 13)?;
        // Right: mean episode return ± std per set (returns are <= 0 with -1/0 rewards).
        let n = self.returns.len().max(1);
        let low = self
            .returns
            .iter()
            .map(|&(_, m, s)| m - s)
            .fold(0.0, f64::min)
            .min(-1e-9)
            // Room below the deepest error bar for the legend (a line per set).
            * (1.15 + 0.09 * n as f64);
        let high = self
            .returns
            .iter()
            .map(|&(_, m, s)| m + s)
            .fold(0.0, f64::max);
        let mut c = ChartBuilder::on(&right)
            .caption("mean episode return", (FAMILY, 20))
            .margin(14)
            .x_label_area_size(20)
            .y_label_area_size(62)
            .build_cartesian_2d(0.0..n as f64, low..high.max(0.0) + 1e-9)
            .map_err(e2s)?;
        draw_mesh(&mut c, None, "return (mean ± std)", 8, 13)?;
        for (i, (name, m, s)) in self.returns.iter().enumerate() {
            let (m, s) = (*m, *s);
            let col = colour(i);
            let x = i as f64;
            c.draw_series(std::iter::once(Rectangle::new(
                [(x + 0.2, 0.0), (x + 0.8, m)],
                col.mix(0.85).filled(),
            )))
            .map_err(e2s)?
            .label(format!("{name}: {}", tick(m)))
            .legend(move |(x, y)| {
                Rectangle::new([(x, y - 5), (x + 14, y + 5)], col.mix(0.85).filled())
            });
            c.draw_series(std::iter::once(PathElement::new(
                vec![(x + 0.5, m - s), (x + 0.5, m + s)],
                BLACK.stroke_width(2),
            )))
            .map_err(e2s)?;
        }
        legend(&mut c, SeriesLabelPosition::LowerRight, 13)
    }
}

/// Lines (e.g. a run's test and train success per epoch), 800 x 500.
pub fn lines(path: &Path, axes: &Axes, lines: &[Line]) -> Result<(), FigureError> {
    save(path, (800, 500), &Lines(axes, lines))
}

/// Lines with bands (e.g. each method's success across seeds), 800 x 500.
pub fn bands(path: &Path, axes: &Axes, bands: &[Band]) -> Result<(), FigureError> {
    save(path, (800, 500), &Bands(axes, bands))
}

/// Histogram panels side by side, 480 x 360 each.
pub fn histograms(path: &Path, panels: &[Panel]) -> Result<(), FigureError> {
    save(
        path,
        (480 * panels.len().max(1) as u32, 360),
        &Histograms(panels),
    )
}

/// `dexlfd dataset stats --png`: the dataset's goal distances `d(g_init, g_o)` and episode
/// returns, side by side.
pub fn dataset_histograms(
    path: &Path,
    s: &dexlfd_datasets::stats::DatasetStats,
) -> Result<(), FigureError> {
    let panel = |title: &str, x: &str, h: &dexlfd_datasets::stats::Histogram| Panel {
        title: title.into(),
        x_label: x.into(),
        edges: h.edges.clone(),
        counts: h.counts.clone(),
    };
    histograms(
        path,
        &[
            panel(
                "goal distance per episode",
                "d(g_init, g_o)",
                &s.goal_distance_histogram,
            ),
            panel("episode return", "return", &s.return_histogram),
        ],
    )
}

/// Demo sets side by side (thesis Fig. 4.6): per set, the share of episodes per goal-distance
/// bin (`edges`), and the mean return ± std; 1000 x 420.
pub fn demo_sets(
    path: &Path,
    edges: &[f64],
    shares: &[(String, Vec<f64>)],
    returns: &[(String, f64, f64)],
) -> Result<(), FigureError> {
    save(
        path,
        (1000, 420),
        &DemoSets {
            edges,
            shares,
            returns,
        },
    )
}

/// A run's learning curve: test and train success per epoch, as `curve.png` and `curve.svg`
/// in `dir`.
pub fn run_curve(
    dir: &Path,
    title: &str,
    history: &[crate::EpochMetrics],
) -> Result<(), FigureError> {
    let axes = Axes {
        title: title.to_string(),
        x_label: "epoch".into(),
        y_label: "success rate".into(),
        y_range: Some((0.0, 1.0)),
    };
    let ls = [
        Line {
            name: "test (deterministic)".into(),
            points: history
                .iter()
                .map(|m| (m.epoch as f64, m.test_success))
                .collect(),
        },
        Line {
            name: "train (exploring)".into(),
            points: history
                .iter()
                .map(|m| (m.epoch as f64, m.train_success))
                .collect(),
        },
    ];
    lines(&dir.join("curve.png"), &axes, &ls)?;
    lines(&dir.join("curve.svg"), &axes, &ls)
}

#[cfg(test)]
mod tests {
    use super::{caption_size, tick};

    #[test]
    fn long_captions_get_a_smaller_font_that_fits() {
        let short = "test success on point-push";
        assert_eq!(caption_size(short, 800, 20.0), 20.0);
        let long = "discriminator accuracy on agent and expert rows, shadow-block-thesis (mean ± std over seeds)";
        let size = caption_size(long, 800, 20.0);
        assert!(size < 20.0, "{size}");
        assert!(0.55 * size * long.chars().count() as f64 <= 800.0 - 28.0 + 1e-9);
        assert_eq!(caption_size(&"x".repeat(500), 800, 20.0), 11.0);
    }

    #[test]
    fn ticks_are_short_numbers() {
        assert_eq!(tick(0.0), "0");
        assert_eq!(tick(0.25), "0.25");
        assert_eq!(tick(1.5), "1.5");
        assert_eq!(tick(10.0), "10");
        assert_eq!(tick(250.0), "250");
        assert_eq!(tick(25_000.0), "25k");
        assert_eq!(tick(1_200_000.0), "1.2M");
        assert_eq!(tick(-0.5), "-0.5");
    }
}
