//! The default blueprints of an episode, a dataset and a run.
use super::*;

/// Sends `b` as the active and default blueprint.
pub(super) fn send_blueprint(rec: &RecordingStream, b: Blueprint) -> Result<(), ViewerError> {
    b.send(rec, true, true)
}

/// 3D scene beside the time series, info below; with `overview`, a dataset tab too.
pub fn episode_blueprint(overview: bool, layout: Layout) -> Blueprint {
    let episode = episode_container(layout);
    let root = if overview {
        Part::tabs(vec![
            episode,
            Part::horizontal(vec![
                Part::view("BarChartView", "Returns", "/dataset/returns"),
                Part::view(
                    "BarChartView",
                    "Goal distance d(g_init, g)",
                    "/dataset/goal_distance",
                ),
                Part::view("TextDocumentView", "Dataset", "/dataset/info"),
            ])
            .named("Dataset"),
        ])
    } else {
        episode
    };
    Blueprint::new(root)
}

/// The episode tab: the 3D scene beside the time series (joints and goal series where the
/// episode has them), the episode's info below them.
fn episode_container(layout: Layout) -> Part {
    let mut series = Vec::new();
    if layout.joints {
        series.push(Part::view(
            "TimeSeriesView",
            "Joint targets vs positions",
            "/plots/joints",
        ));
    }
    if layout.goal {
        series.push(Part::view(
            "TimeSeriesView",
            "Goal: distance, height or angle",
            "/plots/goal",
        ));
    }
    series.push(Part::view("TimeSeriesView", "Action", "/plots/action"));
    series.push(Part::horizontal(vec![
        Part::view("TimeSeriesView", "Reward and success", "/plots/task"),
        Part::view("TextDocumentView", "Episode", "/info"),
    ]));
    let plots = Part::vertical(series);
    let scene = Part::view("Spatial3DView", "Scene", "/world").with_eye(layout.eye);
    let scene = if layout.camera {
        Part::vertical(vec![
            scene,
            Part::view("Spatial2DView", "Camera", "/camera"),
        ])
        .with_shares(vec![0.6, 0.4])
    } else {
        scene
    };
    Part::horizontal(vec![scene, plots])
        .with_shares(vec![0.55, 0.45])
        .named("Episode")
}

/// Learning curves.
pub fn run_blueprint() -> Blueprint {
    Blueprint::new(run_container())
}

/// A run's learning curves, and its evaluation episodes (`dexlfd eval`) in a second tab.
pub fn run_with_eval_blueprint(layout: Layout) -> Blueprint {
    Blueprint::new(Part::tabs(vec![run_container(), episode_container(layout)]))
}

fn run_container() -> Part {
    Part::vertical(vec![
        Part::horizontal(vec![
            Part::view("TimeSeriesView", "Success", "/curves/success"),
            Part::view("TimeSeriesView", "Losses", "/curves/loss"),
        ]),
        Part::horizontal(vec![
            Part::view("TimeSeriesView", "Expert buffer", "/curves/expert"),
            Part::view(
                "TimeSeriesView",
                "Method (discriminator accuracy, Q-filter, GAIL weight)",
                "/curves/method",
            ),
            Part::view("TextDocumentView", "Run", "/run_info"),
        ]),
    ])
    .named("Learning curves")
}
