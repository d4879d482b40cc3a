//! Small PNG charts without system dependencies (no fonts to install): a raster canvas with
//! a built-in 5x7 pixel font, used for dataset histograms.

use std::path::Path;

use anyhow::Context as _;
use dexlfd_datasets::stats::Histogram;

/// 5x7 glyphs, one byte per row (low 5 bits, most significant bit on the left).
fn glyph(c: char) -> [u8; 7] {
    match c.to_ascii_uppercase() {
        '0' => [14, 17, 19, 21, 25, 17, 14],
        '1' => [4, 12, 4, 4, 4, 4, 14],
        '2' => [14, 17, 1, 2, 4, 8, 31],
        '3' => [31, 2, 4, 2, 1, 17, 14],
        '4' => [2, 6, 10, 18, 31, 2, 2],
        '5' => [31, 16, 30, 1, 1, 17, 14],
        '6' => [6, 8, 16, 30, 17, 17, 14],
        '7' => [31, 1, 2, 4, 8, 8, 8],
        '8' => [14, 17, 17, 14, 17, 17, 14],
        '9' => [14, 17, 17, 15, 1, 2, 12],
        'A' => [14, 17, 17, 31, 17, 17, 17],
        'B' => [30, 17, 17, 30, 17, 17, 30],
        'C' => [14, 17, 16, 16, 16, 17, 14],
        'D' => [28, 18, 17, 17, 17, 18, 28],
        'E' => [31, 16, 16, 30, 16, 16, 31],
        'F' => [31, 16, 16, 30, 16, 16, 16],
        'G' => [14, 17, 16, 23, 17, 17, 15],
        'H' => [17, 17, 17, 31, 17, 17, 17],
        'I' => [14, 4, 4, 4, 4, 4, 14],
        'J' => [7, 2, 2, 2, 2, 18, 12],
        'K' => [17, 18, 20, 24, 20, 18, 17],
        'L' => [16, 16, 16, 16, 16, 16, 31],
        'M' => [17, 27, 21, 21, 17, 17, 17],
        'N' => [17, 17, 25, 21, 19, 17, 17],
        'O' => [14, 17, 17, 17, 17, 17, 14],
        'P' => [30, 17, 17, 30, 16, 16, 16],
        'Q' => [14, 17, 17, 17, 21, 18, 13],
        'R' => [30, 17, 17, 30, 20, 18, 17],
        'S' => [15, 16, 16, 14, 1, 1, 30],
        'T' => [31, 4, 4, 4, 4, 4, 4],
        'U' => [17, 17, 17, 17, 17, 17, 14],
        'V' => [17, 17, 17, 17, 17, 10, 4],
        'W' => [17, 17, 17, 21, 21, 21, 10],
        'X' => [17, 17, 10, 4, 10, 17, 17],
        'Y' => [17, 17, 10, 4, 4, 4, 4],
        'Z' => [31, 1, 2, 4, 8, 16, 31],
        '.' => [0, 0, 0, 0, 0, 12, 12],
        ',' => [0, 0, 0, 0, 12, 4, 8],
        '-' => [0, 0, 0, 31, 0, 0, 0],
        '+' => [0, 4, 4, 31, 4, 4, 0],
        '(' => [2, 4, 8, 8, 8, 4, 2],
        ')' => [8, 4, 2, 2, 2, 4, 8],
        ':' => [0, 12, 12, 0, 12, 12, 0],
        '%' => [24, 25, 2, 4, 8, 19, 3],
        '/' => [0, 1, 2, 4, 8, 16, 0],
        '=' => [0, 0, 31, 0, 31, 0, 0],
        '_' => [0, 0, 0, 0, 0, 0, 31],
        '[' => [14, 8, 8, 8, 8, 8, 14],
        ']' => [14, 2, 2, 2, 2, 2, 14],
        _ => [0; 7],
    }
}

/// An RGB raster.
pub struct Canvas {
    pub width: usize,
    pub height: usize,
    pixels: Vec<[u8; 3]>,
}

pub const WHITE: [u8; 3] = [255, 255, 255];
pub const BLACK: [u8; 3] = [20, 20, 20];
pub const GREY: [u8; 3] = [200, 200, 200];
/// Series colours (colour-blind friendly).
pub const PALETTE: [[u8; 3]; 6] = [
    [0, 114, 178],
    [213, 94, 0],
    [0, 158, 115],
    [204, 121, 167],
    [230, 159, 0],
    [86, 180, 233],
];

impl Canvas {
    pub fn new(width: usize, height: usize) -> Self {
        Canvas {
            width,
            height,
            pixels: vec![WHITE; width * height],
        }
    }

    /// Replaces every pixel from row-major RGB bytes (3 per pixel).
    pub fn set_rgb(&mut self, rgb: &[u8]) {
        for (p, c) in self.pixels.iter_mut().zip(rgb.chunks_exact(3)) {
            *p = [c[0], c[1], c[2]];
        }
    }

    pub fn set(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as usize) < self.width && (y as usize) < self.height {
            self.pixels[y as usize * self.width + x as usize] = c;
        }
    }

    pub fn rect(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, c: [u8; 3]) {
        for y in y0.min(y1)..=y0.max(y1) {
            for x in x0.min(x1)..=x0.max(x1) {
                self.set(x, y, c);
            }
        }
    }

    /// A line `thick` pixels wide.
    pub fn line(&mut self, (x0, y0): (f64, f64), (x1, y1): (f64, f64), c: [u8; 3], thick: i64) {
        let n = ((x1 - x0).abs().max((y1 - y0).abs()).ceil() as usize).max(1);
        for i in 0..=n {
            let t = i as f64 / n as f64;
            let (x, y) = (
                (x0 + t * (x1 - x0)).round() as i64,
                (y0 + t * (y1 - y0)).round() as i64,
            );
            self.rect(
                x - thick / 2,
                y - thick / 2,
                x + (thick - 1) / 2,
                y + (thick - 1) / 2,
                c,
            );
        }
    }

    /// Text at (x, y) (top left), each font pixel `scale` pixels.
    pub fn text(&mut self, x: i64, y: i64, s: &str, c: [u8; 3], scale: i64) {
        for (i, ch) in s.chars().enumerate() {
            let g = glyph(ch);
            let ox = x + i as i64 * 6 * scale;
            for (row, bits) in g.iter().enumerate() {
                for col in 0..5 {
                    if bits & (16 >> col) != 0 {
                        let (px, py) = (ox + col * scale, y + row as i64 * scale);
                        self.rect(px, py, px + scale - 1, py + scale - 1, c);
                    }
                }
            }
        }
    }

    /// Width in pixels of `s` at `scale`.
    pub fn text_width(s: &str, scale: i64) -> i64 {
        s.chars().count() as i64 * 6 * scale
    }

    /// Axes of a line chart in the frame `(left, right, top, bottom)`: five y ticks placed by
    /// `py`, the x range's ends and the x label under it.
    pub fn axes(
        &mut self,
        (l, r, t, b): (i64, i64, i64, i64),
        (x0, x1): (f64, f64),
        (y0, y1): (f64, f64),
        x_label: &str,
        py: &dyn Fn(f64) -> f64,
    ) {
        self.line((l as f64, b as f64), (r as f64, b as f64), BLACK, 1);
        self.line((l as f64, t as f64), (l as f64, b as f64), BLACK, 1);
        for k in 0..=4 {
            let y = y0 + (y1 - y0) * k as f64 / 4.0;
            let s = label(y);
            self.line((l as f64 - 4.0, py(y)), (l as f64, py(y)), BLACK, 1);
            self.text(
                l - 8 - Canvas::text_width(&s, 1),
                py(y) as i64 - 3,
                &s,
                BLACK,
                1,
            );
        }
        let (lo, hi) = (label(x0), label(x1));
        self.text(l, b + 8, &lo, BLACK, 1);
        self.text(r - Canvas::text_width(&hi, 1), b + 8, &hi, BLACK, 1);
        let w = Canvas::text_width(x_label, 1);
        self.text(l + (r - l) / 2 - w / 2, b + 24, x_label, GREY, 1);
    }

    pub fn save_png(&self, path: &Path) -> anyhow::Result<()> {
        let file =
            std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
        let mut enc = png::Encoder::new(
            std::io::BufWriter::new(file),
            self.width as u32,
            self.height as u32,
        );
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc
            .write_header()
            .with_context(|| format!("writing {}", path.display()))?;
        let data: Vec<u8> = self.pixels.iter().flatten().copied().collect();
        w.write_image_data(&data)
            .with_context(|| format!("writing {}", path.display()))?;
        Ok(())
    }
}

/// Short number labels: 3 significant digits.
pub fn label(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (0.01..10000.0).contains(&a) {
        let digits = (2 - a.log10().floor() as i32).max(0) as usize;
        format!("{v:.digits$}")
    } else {
        format!("{v:.1e}")
    }
}

/// Side-by-side bar charts of histograms, one panel each, into a PNG.
pub fn histograms_png(path: &Path, panels: &[(&str, &Histogram)]) -> anyhow::Result<()> {
    let (pw, ph) = (420i64, 300i64);
    let mut c = Canvas::new((pw * panels.len() as i64) as usize, ph as usize);
    for (i, (title, h)) in panels.iter().enumerate() {
        let ox = i as i64 * pw;
        let (l, r, t, b) = (ox + 50, ox + pw - 15, 35i64, ph - 40);
        c.text(ox + 10, 10, title, BLACK, 2);
        let max = h.counts.iter().copied().max().unwrap_or(0).max(1);
        c.line((l as f64, b as f64), (r as f64, b as f64), BLACK, 1);
        c.line((l as f64, t as f64), (l as f64, b as f64), BLACK, 1);
        let n = h.counts.len().max(1) as i64;
        let bw = (r - l) / n;
        for (k, &count) in h.counts.iter().enumerate() {
            let x0 = l + k as i64 * bw + 1;
            let top = b - ((count as f64 / max as f64) * (b - t) as f64) as i64;
            if count > 0 {
                c.rect(x0, top, x0 + bw - 2, b - 1, PALETTE[i % PALETTE.len()]);
            }
        }
        c.text(
            l - 8 - Canvas::text_width(&max.to_string(), 1),
            t,
            &max.to_string(),
            BLACK,
            1,
        );
        c.text(l - 14, b - 4, "0", BLACK, 1);
        let lo = label(h.edges[0]);
        let hi = label(*h.edges.last().unwrap_or(&0.0));
        c.text(l, b + 8, &lo, BLACK, 1);
        c.text(r - Canvas::text_width(&hi, 1), b + 8, &hi, BLACK, 1);
        c.text(l + (r - l) / 2 - 30, b + 22, "episodes per bin", GREY, 1);
    }
    c.save_png(path)
}

/// Line chart of one or more series `(name, points)` into a PNG, `y` from `y_range` (or the
/// data's range), with a legend; learning curves (`dexlfd train`).
pub fn curves_png(
    path: &Path,
    title: &str,
    x_label: &str,
    series: &[(&str, Vec<(f64, f64)>)],
    y_range: Option<(f64, f64)>,
) -> anyhow::Result<()> {
    let (w, h) = (640i64, 400i64);
    let mut c = Canvas::new(w as usize, h as usize);
    let (l, r, t, b) = (60i64, w - 20, 40i64, h - 50);
    c.text(10, 10, title, BLACK, 2);
    let pts = series
        .iter()
        .flat_map(|(_, p)| p.iter().map(|&(x, y)| (x, y, y)));
    let (x0, x1, y0, y1) = bounds(pts, y_range);
    let px = |x: f64| l as f64 + (x - x0) / (x1 - x0) * (r - l) as f64;
    let py = |y: f64| b as f64 - (y - y0) / (y1 - y0) * (b - t) as f64;
    c.axes((l, r, t, b), (x0, x1), (y0, y1), x_label, &py);
    for (i, (name, p)) in series.iter().enumerate() {
        let col = PALETTE[i % PALETTE.len()];
        for seg in p.windows(2) {
            c.line(
                (px(seg[0].0), py(seg[0].1)),
                (px(seg[1].0), py(seg[1].1)),
                col,
                2,
            );
        }
        if p.len() == 1 {
            c.rect(
                px(p[0].0) as i64 - 2,
                py(p[0].1) as i64 - 2,
                px(p[0].0) as i64 + 2,
                py(p[0].1) as i64 + 2,
                col,
            );
        }
        let ly = t + 6 + 14 * i as i64;
        c.rect(l + 10, ly, l + 22, ly + 6, col);
        c.text(l + 28, ly, name, BLACK, 1);
    }
    c.save_png(path)
}

/// One summarised series of a band chart: per point `(x, centre, low, high)`.
pub struct BandSeries<'a> {
    pub name: &'a str,
    pub points: Vec<(f64, f64, f64, f64)>,
}

/// The x and y ranges of points `(x, y_low, y_high)` (y from `y_range` when given), widened
/// to a unit range where empty or flat.
fn bounds(
    points: impl Iterator<Item = (f64, f64, f64)>,
    y_range: Option<(f64, f64)>,
) -> (f64, f64, f64, f64) {
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for (x, lo, hi) in points {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(lo);
        y1 = y1.max(hi);
    }
    if !x0.is_finite() {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    if let Some(r) = y_range {
        (y0, y1) = r;
    }
    (
        x0,
        if x1 > x0 { x1 } else { x0 + 1.0 },
        y0,
        if y1 > y0 { y1 } else { y0 + 1.0 },
    )
}

/// The ranges of band series.
fn band_bounds(series: &[BandSeries], y_range: Option<(f64, f64)>) -> (f64, f64, f64, f64) {
    let pts = series
        .iter()
        .flat_map(|s| s.points.iter().map(|&(x, _, lo, hi)| (x, lo, hi)));
    bounds(pts, y_range)
}

/// Curves with shaded bands (mean ± std, or median and IQR) into a PNG.
pub fn bands_png(
    path: &Path,
    title: &str,
    x_label: &str,
    series: &[BandSeries],
    y_range: Option<(f64, f64)>,
) -> anyhow::Result<()> {
    let (w, h) = (720i64, 440i64);
    let mut c = Canvas::new(w as usize, h as usize);
    let (l, r, t, b) = (60i64, w - 20, 40i64, h - 50);
    let (x0, x1, y0, y1) = band_bounds(series, y_range);
    let px = |x: f64| l as f64 + (x - x0) / (x1 - x0) * (r - l) as f64;
    let py = |y: f64| (b as f64 - (y - y0) / (y1 - y0) * (b - t) as f64).clamp(t as f64, b as f64);
    // Bands first (pale, column by column), then the centre lines on top.
    for (i, s) in series.iter().enumerate() {
        let col = PALETTE[i % PALETTE.len()];
        let pale = col.map(|v| (v as u16 + 3 * 255).div_euclid(4) as u8);
        for seg in s.points.windows(2) {
            let (a, z) = (seg[0], seg[1]);
            let (xa, xz) = (px(a.0) as i64, px(z.0) as i64);
            for x in xa..=xz {
                let f = if xz > xa {
                    (x - xa) as f64 / (xz - xa) as f64
                } else {
                    0.0
                };
                let lo = a.2 + f * (z.2 - a.2);
                let hi = a.3 + f * (z.3 - a.3);
                c.rect(x, py(hi) as i64, x, py(lo) as i64, pale);
            }
        }
    }
    c.text(10, 10, title, BLACK, 2);
    c.axes((l, r, t, b), (x0, x1), (y0, y1), x_label, &py);
    for (i, s) in series.iter().enumerate() {
        let col = PALETTE[i % PALETTE.len()];
        for seg in s.points.windows(2) {
            c.line(
                (px(seg[0].0), py(seg[0].1)),
                (px(seg[1].0), py(seg[1].1)),
                col,
                2,
            );
        }
        let ly = t + 6 + 14 * i as i64;
        c.rect(l + 10, ly, l + 22, ly + 6, col);
        c.text(l + 28, ly, s.name, BLACK, 1);
    }
    c.save_png(path)
}

/// The same chart as [`bands_png`], as SVG.
pub fn bands_svg(
    path: &Path,
    title: &str,
    x_label: &str,
    series: &[BandSeries],
    y_range: Option<(f64, f64)>,
) -> anyhow::Result<()> {
    use std::fmt::Write as _;
    let (w, h) = (720.0, 440.0);
    let (l, r, t, b) = (60.0, w - 20.0, 40.0, h - 50.0);
    let (x0, x1, y0, y1) = band_bounds(series, y_range);
    let px = |x: f64| l + (x - x0) / (x1 - x0) * (r - l);
    let py = |y: f64| (b - (y - y0) / (y1 - y0) * (b - t)).clamp(t, b);
    let esc = |s: &str| {
        s.replace('&', "&amp;")
            .replace('<', "&lt;")
            .replace('>', "&gt;")
    };
    let hex = |c: [u8; 3]| format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2]);
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="11">"#
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        s,
        r#"<text x="10" y="22" font-size="15">{}</text>"#,
        esc(title)
    );
    for (i, ser) in series.iter().enumerate() {
        let col = hex(PALETTE[i % PALETTE.len()]);
        let upper = ser
            .points
            .iter()
            .map(|p| format!("{:.1},{:.1}", px(p.0), py(p.3)));
        let lower = ser
            .points
            .iter()
            .rev()
            .map(|p| format!("{:.1},{:.1}", px(p.0), py(p.2)));
        let poly: Vec<String> = upper.chain(lower).collect();
        let _ = writeln!(
            s,
            r#"<polygon points="{}" fill="{col}" fill-opacity="0.2" stroke="none"/>"#,
            poly.join(" ")
        );
        let line: Vec<String> = ser
            .points
            .iter()
            .map(|p| format!("{:.1},{:.1}", px(p.0), py(p.1)))
            .collect();
        let _ = writeln!(
            s,
            r#"<polyline points="{}" fill="none" stroke="{col}" stroke-width="2"/>"#,
            line.join(" ")
        );
        let ly = t + 8.0 + 16.0 * i as f64;
        let _ = writeln!(
            s,
            r#"<rect x="{}" y="{}" width="12" height="8" fill="{col}"/><text x="{}" y="{}">{}</text>"#,
            l + 10.0,
            ly - 7.0,
            l + 28.0,
            ly,
            esc(ser.name)
        );
    }
    let _ = writeln!(
        s,
        r#"<path d="M{l},{t} V{b} H{r}" fill="none" stroke="black"/>"#
    );
    for k in 0..=4 {
        let y = y0 + (y1 - y0) * k as f64 / 4.0;
        let _ = writeln!(
            s,
            r#"<text x="{}" y="{:.1}" text-anchor="end">{}</text>"#,
            l - 6.0,
            py(y) + 4.0,
            label(y)
        );
    }
    let _ = writeln!(
        s,
        r#"<text x="{l}" y="{}">{}</text><text x="{r}" y="{}" text-anchor="end">{}</text>"#,
        b + 16.0,
        label(x0),
        b + 16.0,
        label(x1)
    );
    let _ = writeln!(
        s,
        r#"<text x="{}" y="{}" text-anchor="middle" fill="grey">{}</text>"#,
        (l + r) / 2.0,
        b + 34.0,
        esc(x_label)
    );
    s.push_str("</svg>\n");
    std::fs::write(path, s).with_context(|| format!("writing {}", path.display()))
}

/// Demo-set comparison (thesis Fig. 4.6): the share of episodes per goal-distance bin of each
/// dataset as outlined steps in one panel, the mean return ± std of each as bars in another.
pub fn demo_sets_png(
    path: &Path,
    edges: &[f64],
    shares: &[(&str, Vec<f64>)],
    returns: &[(&str, f64, f64)],
) -> anyhow::Result<()> {
    let (pw, ph) = (480i64, 340i64);
    let mut c = Canvas::new((2 * pw) as usize, ph as usize);
    // Left: distributions of d(g_init, g_o).
    let (l, r, t, b) = (55i64, pw - 15, 40i64, ph - 45);
    c.text(10, 10, "goal distance d(g_init, g_o)", BLACK, 2);
    let top = shares
        .iter()
        .flat_map(|(_, v)| v.iter().copied())
        .fold(0.0, f64::max)
        .max(1e-9);
    let n = edges.len().saturating_sub(1).max(1);
    let bw = (r - l) as f64 / n as f64;
    let py = |v: f64| b as f64 - v / top * (b - t) as f64;
    for (i, (name, v)) in shares.iter().enumerate() {
        let col = PALETTE[i % PALETTE.len()];
        let mut prev = b as f64;
        for (k, &share) in v.iter().enumerate() {
            let (x0, x1) = (l as f64 + k as f64 * bw, l as f64 + (k + 1) as f64 * bw);
            c.line((x0, prev), (x0, py(share)), col, 2);
            c.line((x0, py(share)), (x1, py(share)), col, 2);
            prev = py(share);
        }
        c.line((r as f64, prev), (r as f64, b as f64), col, 2);
        let ly = t + 4 + 14 * i as i64;
        c.rect(r - 150, ly, r - 138, ly + 6, col);
        c.text(r - 132, ly, name, BLACK, 1);
    }
    c.line((l as f64, b as f64), (r as f64, b as f64), BLACK, 1);
    c.line((l as f64, t as f64), (l as f64, b as f64), BLACK, 1);
    let top_label = label(top);
    c.text(
        l - 8 - Canvas::text_width(&top_label, 1),
        t,
        &top_label,
        BLACK,
        1,
    );
    c.text(l - 14, b - 4, "0", BLACK, 1);
    let (lo, hi) = (label(edges[0]), label(*edges.last().unwrap_or(&1.0)));
    c.text(l, b + 8, &lo, BLACK, 1);
    c.text(r - Canvas::text_width(&hi, 1), b + 8, &hi, BLACK, 1);
    c.text(
        l + (r - l) / 2 - 60,
        b + 24,
        "share of episodes per bin",
        GREY,
        1,
    );
    // Right: mean episode return with ± std whiskers (returns are <= 0 with -1/0 rewards).
    let ox = pw;
    let (l, r) = (ox + 60, ox + pw - 20);
    c.text(ox + 10, 10, "mean episode return", BLACK, 2);
    let lowest = returns
        .iter()
        .map(|&(_, m, s)| m - s)
        .fold(0.0, f64::min)
        .min(-1e-9);
    let highest = returns.iter().map(|&(_, m, s)| m + s).fold(0.0, f64::max);
    let py = |v: f64| t as f64 + (highest - v) / (highest - lowest) * (b - t) as f64;
    let slot = (r - l) / returns.len().max(1) as i64;
    for (i, &(name, m, s)) in returns.iter().enumerate() {
        let col = PALETTE[i % PALETTE.len()];
        let x0 = l + i as i64 * slot + slot / 4;
        let x1 = l + (i as i64 + 1) * slot - slot / 4;
        c.rect(x0, py(0.0) as i64, x1, py(m) as i64, col);
        let xm = ((x0 + x1) / 2) as f64;
        c.line((xm, py(m - s)), (xm, py(m + s)), BLACK, 1);
        let txt = label(m);
        c.text(
            (x0 + x1) / 2 - Canvas::text_width(&txt, 1) / 2,
            b + 8,
            &txt,
            BLACK,
            1,
        );
        c.text(
            (x0 + x1) / 2 - Canvas::text_width(name, 1) / 2,
            b + 22,
            name,
            BLACK,
            1,
        );
    }
    c.line((l as f64, py(0.0)), (r as f64, py(0.0)), BLACK, 1);
    c.line((l as f64, t as f64), (l as f64, b as f64), BLACK, 1);
    let low = label(lowest);
    c.text(l - 8 - Canvas::text_width(&low, 1), b - 4, &low, BLACK, 1);
    c.text(l - 14, py(0.0) as i64 - 3, "0", BLACK, 1);
    c.save_png(path)
}
