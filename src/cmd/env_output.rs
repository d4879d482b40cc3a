//! What `dexlfd env` prints and writes: a check beside its reference task's, and camera frames
//! as PNG.

/// The exploration and holding-still numbers of a check, beside a reference task's: the
/// comparison that shows whether HER has anything to learn from (REPRODUCTION.md, "teleop").
pub(super) fn side_by_side(
    c: &dexlfd_sim::EnvReport,
    reference: Option<&dexlfd_sim::EnvReport>,
) -> String {
    let kept = |r: &dexlfd_sim::EnvReport| match r.objects_kept_exploring {
        Some(k) => format!("{k} of {}", r.episodes),
        None => "-".into(),
    };
    let still = |r: &dexlfd_sim::EnvReport| {
        format!(
            "{} of {}",
            (r.success_rate_zero * r.episodes as f64).round(),
            r.episodes
        )
    };
    let relabel = |r: &dexlfd_sim::EnvReport| format!("{:.3}", r.relabel_success_exploring);
    type Cell<'a> = &'a dyn Fn(&dexlfd_sim::EnvReport) -> String;
    let rows: [(&str, Cell); 3] = [
        (
            "objects kept under exploration noise (0.2, 30% random)",
            &kept,
        ),
        ("relabelled step pairs that succeed", &relabel),
        ("holding still (zero action) succeeds", &still),
    ];
    let mut out = String::new();
    let Some(r) = reference else {
        if c.objects_kept_exploring.is_some() {
            out += &format!("  {}: {}\n", rows[0].0, kept(c));
            out += &format!("  {}: {}\n", rows[2].0, still(c));
        }
        return out;
    };
    let w = rows.iter().map(|(n, _)| n.len()).max().unwrap_or(0);
    let a = c.task.len().max(10);
    out += &format!("  {:w$}  {:>a$}  {}\n", "", c.task, r.task);
    for (name, f) in rows {
        out += &format!("  {name:w$}  {:>a$}  {}\n", f(c), f(r));
    }
    out
}

/// An RGB image (8 bits per channel, row-major) as a PNG file.
pub(super) fn save_rgb_png(
    path: &std::path::Path,
    width: usize,
    height: usize,
    rgb: &[u8],
) -> anyhow::Result<()> {
    use anyhow::Context as _;
    let f = std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut e = png::Encoder::new(std::io::BufWriter::new(f), width as u32, height as u32);
    e.set_color(png::ColorType::Rgb);
    e.set_depth(png::BitDepth::Eight);
    let mut w = e
        .write_header()
        .with_context(|| format!("writing {}", path.display()))?;
    w.write_image_data(rgb)
        .with_context(|| format!("writing {}", path.display()))
}
