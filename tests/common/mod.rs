//! Helpers shared by the CLI tests.

use std::path::Path;
use std::process::{Command, Output};

/// The output of a command that must have succeeded (else both streams in the panic).
#[allow(dead_code)] // not every test file uses every helper
pub fn ok(o: Output) -> Output {
    assert!(
        o.status.success(),
        "dexlfd failed:\nstdout:\n{}\nstderr:\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// A command that must have failed with `needle` in its error output.
#[allow(dead_code)]
pub fn fails_with(o: Output, needle: &str) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "expected a failure, got success");
    assert!(
        err.contains(needle),
        "expected '{needle}' in the error, got:\n{err}"
    );
}

/// Runs the dexlfd binary with `cwd` as working and data directory.
#[allow(dead_code)]
pub fn dexlfd_in(cwd: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dexlfd"))
        .args(args)
        .current_dir(cwd)
        .env("DEXLFD_DATA_DIR", cwd)
        .output()
        .expect("the dexlfd binary runs")
}

/// Entity paths, timelines and whether a blueprint store is there, read back with
/// `rerun rrd print` (the rerun-sdk 0.36.3 in .venv).
#[allow(dead_code)] // not every test file reads recordings
pub fn rrd_contents(rrd: &Path) -> (Vec<String>, Vec<String>, bool) {
    let bin = Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/rerun");
    let o = std::process::Command::new(bin)
        .args(["rrd", "print", "-vv"])
        .arg(rrd)
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut entities: Vec<String> = out
        .lines()
        .filter(|l| l.starts_with("Chunk("))
        .filter_map(|l| l.split(" - ").nth(1))
        .map(|e| e.trim().to_string())
        .collect();
    entities.sort();
    entities.dedup();
    let mut timelines: Vec<String> = out
        .split("index_name: ")
        .skip(1)
        .filter_map(|r| r.split_whitespace().next())
        .map(String::from)
        .collect();
    timelines.sort();
    timelines.dedup();
    let blueprint = out.contains("Blueprint,");
    (entities, timelines, blueprint)
}

/// Checks that `path` is a figure of `width` x `height` pixels that is not blank: a PNG with
/// more than 2% non-white pixels in several colours, or an SVG of that size with text in it.
#[allow(dead_code)]
pub fn assert_figure(path: &Path, width: u32, height: u32) {
    let is_svg = path.extension().is_some_and(|e| e == "svg");
    if is_svg {
        let text = std::fs::read_to_string(path).unwrap();
        assert!(
            text.contains(&format!("width=\"{width}\""))
                && text.contains(&format!("height=\"{height}\"")),
            "{}: not {width}x{height}",
            path.display()
        );
        assert!(
            text.matches("<text").count() >= 5,
            "{}: no labels",
            path.display()
        );
        assert!(text.contains("<polyline") || text.contains("<path") || text.contains("<rect"));
        return;
    }
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let frame = reader.next_frame(&mut buf).unwrap();
    assert_eq!(
        (frame.width, frame.height),
        (width, height),
        "{}",
        path.display()
    );
    let channels = frame.buffer_size() / (frame.width * frame.height) as usize;
    let pixels: Vec<&[u8]> = buf[..frame.buffer_size()].chunks(channels).collect();
    let ink = pixels.iter().filter(|p| p[..3] != [255, 255, 255]).count();
    assert!(
        ink * 50 > pixels.len(),
        "{} looks blank ({ink} coloured pixels)",
        path.display()
    );
    let mut colours: Vec<[u8; 3]> = pixels.iter().map(|p| [p[0], p[1], p[2]]).collect();
    colours.sort();
    colours.dedup();
    assert!(
        colours.len() > 8,
        "{}: only {} colours",
        path.display(),
        colours.len()
    );
}

/// Asserts that two runs' `metrics.csv` agree in every column but the timings (`*_secs`):
/// the same seed trained by two engines, or stopped and resumed, gives the same run.
#[allow(dead_code)]
pub fn assert_same_metrics(a: &Path, b: &Path) {
    let read = |dir: &Path| {
        let text = std::fs::read_to_string(dir.join("metrics.csv"))
            .unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
        let mut lines = text.lines();
        let header: Vec<String> = lines
            .next()
            .unwrap_or_default()
            .split(',')
            .map(String::from)
            .collect();
        let rows: Vec<Vec<String>> = lines
            .map(|l| l.split(',').map(String::from).collect())
            .collect();
        (header, rows)
    };
    let ((ha, ra), (hb, rb)) = (read(a), read(b));
    assert_eq!(
        ha,
        hb,
        "{} and {}: different columns",
        a.display(),
        b.display()
    );
    assert_eq!(
        ra.len(),
        rb.len(),
        "{} and {}: different epochs",
        a.display(),
        b.display()
    );
    for (e, (x, y)) in ra.iter().zip(&rb).enumerate() {
        for (k, name) in ha.iter().enumerate() {
            if !name.ends_with("_secs") {
                assert_eq!(
                    x.get(k),
                    y.get(k),
                    "{} vs {}: epoch {} column {name}",
                    a.display(),
                    b.display(),
                    e + 1
                );
            }
        }
    }
}

/// Fraction of bright pixels (some channel above 170) in the 3D view of a `dexlfd view`
/// screenshot (the left half below the tab bar): the viewer's background and grid are dark,
/// the robots light grey, the block orange.
#[allow(dead_code)]
pub fn bright_fraction(png_path: &Path) -> f64 {
    let decoder = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(png_path).unwrap(),
    ));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    let ch = info.color_type.samples();
    let (w, h) = (info.width as usize, info.height as usize);
    let (mut bright, mut n) = (0usize, 0usize);
    for y in h / 10..h * 9 / 10 {
        for x in w / 20..w / 2 {
            let i = (y * w + x) * ch;
            n += 1;
            if buf[i..i + 3].iter().any(|&c| c > 170) {
                bright += 1;
            }
        }
    }
    bright as f64 / n as f64
}

/// Asserts that every one of `expected` is among the recording's `entities`.
#[allow(dead_code)]
pub fn assert_entities(entities: &[String], expected: &[&str]) {
    for e in expected {
        assert!(
            entities.iter().any(|x| x == e),
            "{e} missing from {entities:?}"
        );
    }
}

/// Runs a study script (`scripts/<name>`) with the test build's binary and `envs`, and returns
/// its stdout; panics with stdout and stderr when it fails.
#[allow(dead_code)]
pub fn run_study_script(name: &str, envs: &[(&str, &std::ffi::OsStr)]) -> String {
    let checkout = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut cmd = Command::new("bash");
    cmd.arg(checkout.join("scripts").join(name))
        .env("DEXLFD_BIN", env!("CARGO_BIN_EXE_dexlfd"));
    for (k, v) in envs {
        cmd.env(k, v);
    }
    let o = cmd.output().unwrap();
    let (out, err) = (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr),
    );
    assert!(o.status.success(), "{out}\n{err}");
    out
}
