//! Blueprints as data: containers and views that `python/dexlfd_py/viewer.py` builds with
//! rerun-sdk's blueprint API (`rerun.blueprint`), the side panels collapsed.

use serde::Serialize;

/// Where a 3D view's eye starts: its position, the point it looks at, and its up direction.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Eye {
    pub position: [f64; 3],
    pub look_target: [f64; 3],
    pub up: [f64; 3],
}

/// A container or a view.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Part {
    /// `Horizontal`, `Vertical`, `Tabs`, or a view class (`Spatial3DView`, `TimeSeriesView`,
    /// `TextDocumentView`, `BarChartView`, `Spatial2DView`).
    pub kind: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// A view's origin entity.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub origin: Option<String>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub children: Vec<Part>,
    /// Column shares (Horizontal) or row shares (Vertical).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub shares: Vec<f64>,
    /// A 3D view's starting eye.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub eye: Option<Eye>,
}

impl Part {
    /// A view of `kind` named `name` showing `origin` and below.
    pub fn view(kind: &'static str, name: &str, origin: &str) -> Part {
        Part {
            kind,
            name: Some(name.to_string()),
            origin: Some(origin.to_string()),
            children: Vec::new(),
            shares: Vec::new(),
            eye: None,
        }
    }

    fn container(kind: &'static str, children: Vec<Part>) -> Part {
        Part {
            kind,
            name: None,
            origin: None,
            children,
            shares: Vec::new(),
            eye: None,
        }
    }

    pub fn horizontal(children: Vec<Part>) -> Part {
        Self::container("Horizontal", children)
    }

    pub fn vertical(children: Vec<Part>) -> Part {
        Self::container("Vertical", children)
    }

    pub fn tabs(children: Vec<Part>) -> Part {
        Self::container("Tabs", children)
    }

    pub fn named(mut self, name: &str) -> Part {
        self.name = Some(name.to_string());
        self
    }

    pub fn with_shares(mut self, shares: Vec<f64>) -> Part {
        self.shares = shares;
        self
    }

    pub fn with_eye(mut self, eye: Option<Eye>) -> Part {
        self.eye = eye;
        self
    }
}

/// A whole blueprint: its root part.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Blueprint {
    pub root: Part,
}

impl Blueprint {
    pub fn new(root: Part) -> Blueprint {
        Blueprint { root }
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("a blueprint serialises")
    }

    /// Sends it to `rec`, as the active and the default blueprint when asked.
    pub fn send(
        &self,
        rec: &crate::RecordingStream,
        make_active: bool,
        make_default: bool,
    ) -> Result<(), crate::ViewerError> {
        rec.send_blueprint(self.to_json(), make_active, make_default)
    }
}
