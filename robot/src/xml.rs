//! A small owned XML tree shared by the MJCF and URDF loaders: it keeps each element's source
//! file and line, so every error can name where the bad element is, and it lets the MJCF
//! loader splice `<include>` files into one tree.

use std::path::{Path, PathBuf};
use std::rc::Rc;

use crate::error::ModelError;

/// One XML element with its attributes in document order.
#[derive(Debug, Clone)]
pub(crate) struct Element {
    pub name: String,
    pub attrs: Vec<(String, String)>,
    pub children: Vec<Element>,
    pub file: Rc<PathBuf>,
    pub line: u32,
}

impl Element {
    pub fn attr(&self, key: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    pub fn children_named<'a>(&'a self, name: &'a str) -> impl Iterator<Item = &'a Element> + 'a {
        self.children.iter().filter(move |c| c.name == name)
    }

    pub fn child(&self, name: &str) -> Option<&Element> {
        self.children.iter().find(|c| c.name == name)
    }

    /// An error located at this element.
    pub fn error(&self, message: impl Into<String>) -> ModelError {
        ModelError::Invalid {
            path: (*self.file).clone(),
            line: self.line,
            element: self.name.clone(),
            message: message.into(),
        }
    }

    pub fn required_attr(&self, key: &str) -> Result<&str, ModelError> {
        self.attr(key)
            .ok_or_else(|| self.error(format!("missing attribute '{key}'")))
    }

    /// Parses a whitespace-separated list of exactly `n` finite numbers.
    pub fn parse_floats(&self, key: &str, text: &str, n: usize) -> Result<Vec<f64>, ModelError> {
        let vals = parse_float_list(text).map_err(|bad| {
            self.error(format!(
                "attribute '{key}': '{bad}' is not a number (in \"{text}\")"
            ))
        })?;
        if vals.len() != n {
            return Err(self.error(format!(
                "attribute '{key}': expected {n} numbers, found {} (\"{text}\")",
                vals.len()
            )));
        }
        if let Some(v) = vals.iter().find(|v| !v.is_finite()) {
            return Err(self.error(format!("attribute '{key}': {v} is not finite")));
        }
        Ok(vals)
    }

    pub fn floats(&self, key: &str, n: usize) -> Result<Option<Vec<f64>>, ModelError> {
        self.attr(key)
            .map(|t| self.parse_floats(key, t, n))
            .transpose()
    }

    pub fn float(&self, key: &str) -> Result<Option<f64>, ModelError> {
        Ok(self.floats(key, 1)?.map(|v| v[0]))
    }
}

fn parse_float_list(text: &str) -> Result<Vec<f64>, String> {
    text.split_whitespace()
        .map(|t| t.parse::<f64>().map_err(|_| t.to_string()))
        .collect()
}

/// Reads and parses one XML file into an owned tree.
pub(crate) fn read_file(path: &Path) -> Result<Element, ModelError> {
    let text = std::fs::read_to_string(path).map_err(|source| ModelError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_str(&text, path)
}

/// Parses XML text; `path` is only used to label errors and elements.
pub(crate) fn parse_str(text: &str, path: &Path) -> Result<Element, ModelError> {
    let doc = roxmltree::Document::parse(text).map_err(|e| ModelError::Xml {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    let file = Rc::new(path.to_path_buf());
    Ok(convert(&doc, doc.root_element(), &file))
}

fn convert(doc: &roxmltree::Document, node: roxmltree::Node, file: &Rc<PathBuf>) -> Element {
    let line = doc.text_pos_at(node.range().start).row;
    Element {
        name: node.tag_name().name().to_string(),
        attrs: node
            .attributes()
            .map(|a| (a.name().to_string(), a.value().to_string()))
            .collect(),
        children: node
            .children()
            .filter(|c| c.is_element())
            .map(|c| convert(doc, c, file))
            .collect(),
        file: Rc::clone(file),
        line,
    }
}
