//! The settings tables a run's parts own (`[goal_gail]`, `[gdp]`, `[pl_cgs]`, ...): kept as
//! TOML values in the run's configuration and read by the part that owns each, as its own
//! type. Every part (method, goal sampler, curriculum) registers the tables it reads.

use std::collections::BTreeMap;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// The settings tables of a run that its parts own (`[goal_gail]`, `[ddpgfd]`, ...), each
/// read by the part that owns it as its own type, with its defaults where a table or a
/// field is not given.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Tables(pub BTreeMap<String, toml::Value>);

impl Tables {
    /// The table `name` as `T` (its defaults where the table or a field is missing).
    pub fn get<T: DeserializeOwned + Default>(&self, name: &str) -> Result<T, String> {
        match self.0.get(name) {
            None => Ok(T::default()),
            Some(v) => v.clone().try_into().map_err(|e| format!("[{name}]: {e}")),
        }
    }

    /// Sets the table `name` to `value`.
    pub fn set<T: Serialize>(&mut self, name: &str, value: &T) -> Result<(), String> {
        let v = toml::Value::try_from(value).map_err(|e| format!("[{name}]: {e}"))?;
        self.0.insert(name.into(), v);
        Ok(())
    }

    /// Changes the table `name` through its type (tests and small budgets).
    pub fn update<T: DeserializeOwned + Default + Serialize>(
        &mut self,
        name: &str,
        change: impl FnOnce(&mut T),
    ) -> Result<(), String> {
        let mut v: T = self.get(name)?;
        change(&mut v);
        self.set(name, &v)
    }
}
