//! The README's first session (record -> train -> compare -> view) runs as written: the block
//! under "A first session" is taken from README.md and run with bash in a fresh folder that
//! sees the repository's `target/` and `experiments/`, and what it says it makes is there.

use std::path::Path;

/// The first ```sh block after the heading `heading`.
fn snippet(readme: &str, heading: &str) -> String {
    let at = readme
        .find(heading)
        .unwrap_or_else(|| panic!("README.md has no heading {heading:?}"));
    let rest = &readme[at..];
    let start = rest.find("```sh\n").expect("a ```sh block") + "```sh\n".len();
    let len = rest[start..].find("```").expect("the block's end");
    rest[start..start + len].to_string()
}

#[test]
fn the_readmes_first_session_runs_as_written() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    assert!(
        readme.lines().count() <= 150,
        "README.md has {} lines; it is for a newcomer's first two minutes (at most 150)",
        readme.lines().count()
    );
    let script = snippet(&readme, "## A first session");
    for cmd in [
        "dexlfd record",
        "dexlfd train",
        "dexlfd compare",
        "dexlfd view",
    ] {
        assert!(script.contains(cmd), "the snippet runs {cmd}:\n{script}");
    }
    // The binary under test is the one the snippet's PATH names (target/<profile>/dexlfd).
    let exe = Path::new(env!("CARGO_BIN_EXE_dexlfd"));
    assert_eq!(exe.parent().unwrap().file_name().unwrap(), "release");
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::os::unix::fs::symlink(root.join("target"), d.join("target")).unwrap();
    std::os::unix::fs::symlink(root.join("experiments"), d.join("experiments")).unwrap();
    let out = std::process::Command::new("bash")
        .arg("-euo")
        .arg("pipefail")
        .arg("-c")
        .arg(&script)
        .current_dir(d)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "the README's snippet failed:\n{script}\n--- stdout\n{}\n--- stderr\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let info = dexlfd_datasets::DatasetReader::open(&d.join("demos/hand")).unwrap();
    assert!(!info.is_empty(), "the recording kept no episode");
    for m in ["her", "goal-sgail"] {
        let metrics = std::fs::read_to_string(d.join("runs").join(m).join("metrics.csv")).unwrap();
        assert_eq!(metrics.lines().count(), 3, "{m}: two epochs\n{metrics}");
    }
    let cmp: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("compare/comparison.json")).unwrap())
            .unwrap();
    assert_eq!(cmp["baseline"], "her");
    assert!(
        cmp["methods"]["goal-sgail"]["stages"]
            .as_array()
            .unwrap()
            .len()
            == 2
    );
    assert!(std::fs::metadata(d.join("demos.rrd")).unwrap().len() > 1000);
}
