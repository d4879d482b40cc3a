//! MJCF `<default>` classes: the attributes each class gives the elements that name it.
use crate::error::ModelError;
use crate::xml::Element;
use std::collections::HashMap;

/// Attributes per element kind (`geom`, `joint`, ...) of one default class.
type ClassAttrs = HashMap<String, Vec<(String, String)>>;

/// Default classes: class name -> (parent class, element kind -> attributes).
pub(super) struct Defaults {
    pub(super) classes: HashMap<String, (Option<String>, ClassAttrs)>,
}

impl Defaults {
    pub(super) fn collect(root: &Element) -> Result<Self, ModelError> {
        let mut d = Defaults {
            classes: HashMap::new(),
        };
        d.classes.insert("main".into(), (None, HashMap::new()));
        for top in root.children_named("default") {
            let name = top.attr("class").unwrap_or("main").to_string();
            d.add_class(top, name, None)?;
        }
        Ok(d)
    }

    fn add_class(
        &mut self,
        el: &Element,
        name: String,
        parent: Option<String>,
    ) -> Result<(), ModelError> {
        let entry = self
            .classes
            .entry(name.clone())
            .or_insert_with(|| (parent.clone(), HashMap::new()));
        if entry.0.is_none() && name != "main" {
            entry.0 = parent;
        }
        for child in &el.children {
            if child.name == "default" {
                let cname = child.required_attr("class")?.to_string();
                self.add_class(child, cname, Some(name.clone()))?;
            } else {
                let attrs = self
                    .classes
                    .get_mut(&name)
                    .map(|c| c.1.entry(child.name.clone()).or_default());
                if let Some(attrs) = attrs {
                    for (k, v) in &child.attrs {
                        attrs.retain(|(kk, _)| kk != k);
                        attrs.push((k.clone(), v.clone()));
                    }
                }
            }
        }
        Ok(())
    }

    pub(super) fn lookup(&self, class: &str, kind: &str, key: &str) -> Option<&str> {
        let mut cur = Some(class);
        while let Some(c) = cur {
            let (parent, elems) = self.classes.get(c)?;
            if let Some(v) = elems
                .get(kind)
                .and_then(|attrs| attrs.iter().find(|(k, _)| k == key))
            {
                return Some(v.1.as_str());
            }
            cur = parent.as_deref();
        }
        None
    }
}
