//! Plain-data arguments read from Python dicts: every key is read by name, and a key nobody read
//! is refused, naming it and the known keys.

use parapose_core::model::LEG_COUNT;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// A dict whose keys are read one by one; [`Fields::finish`] refuses the keys nobody read.
pub(crate) struct Fields<'py> {
    dict: Bound<'py, PyDict>,
    context: &'static str,
    invalid: fn(String) -> PyErr,
    known: Vec<&'static str>,
}

impl<'py> Fields<'py> {
    /// Read `object` (a dict) as `context`; refusals are `invalid(message)`.
    pub(crate) fn new(
        object: &Bound<'py, PyAny>,
        context: &'static str,
        invalid: fn(String) -> PyErr,
    ) -> PyResult<Self> {
        let dict = object
            .cast::<PyDict>()
            .map_err(|_| invalid(format!("{context}: expected a dict, got {}", type_name(object))))?
            .clone();
        Ok(Self { dict, context, invalid, known: Vec::new() })
    }

    pub(crate) fn item(&mut self, key: &'static str) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.known.push(key);
        Ok(self.dict.get_item(key)?.filter(|value| !value.is_none()))
    }

    pub(crate) fn float(&mut self, key: &'static str) -> PyResult<Option<f64>> {
        let (context, invalid) = (self.context, self.invalid);
        self.item(key)?
            .map(|v| v.extract::<f64>().map_err(|_| invalid(format!("{context}.{key}: expected a number"))))
            .transpose()
    }

    pub(crate) fn float_or(&mut self, key: &'static str, default: f64) -> PyResult<f64> {
        Ok(self.float(key)?.unwrap_or(default))
    }

    pub(crate) fn seed(&mut self, key: &'static str) -> PyResult<Option<u64>> {
        let (context, invalid) = (self.context, self.invalid);
        self.item(key)?
            .map(|v| {
                v.extract::<u64>().map_err(|_| invalid(format!("{context}.{key}: expected an integer >= 0")))
            })
            .transpose()
    }

    pub(crate) fn string(&mut self, key: &'static str) -> PyResult<Option<String>> {
        let (context, invalid) = (self.context, self.invalid);
        self.item(key)?
            .map(|v| {
                v.extract::<String>().map_err(|_| invalid(format!("{context}.{key}: expected a string")))
            })
            .transpose()
    }

    pub(crate) fn floats(&mut self, key: &'static str) -> PyResult<Option<Vec<f64>>> {
        let (context, invalid) = (self.context, self.invalid);
        self.item(key)?
            .map(|v| {
                v.extract::<Vec<f64>>()
                    .map_err(|_| invalid(format!("{context}.{key}: expected a sequence of numbers")))
            })
            .transpose()
    }

    /// A number for all six joints, or six numbers.
    pub(crate) fn per_joint(&mut self, key: &'static str, default: f64) -> PyResult<[f64; LEG_COUNT]> {
        let (context, invalid) = (self.context, self.invalid);
        match self.item(key)? {
            None => Ok([default; LEG_COUNT]),
            Some(v) => {
                if let Ok(value) = v.extract::<f64>() {
                    return Ok([value; LEG_COUNT]);
                }
                v.extract::<[f64; LEG_COUNT]>().map_err(|_| {
                    invalid(format!("{context}.{key}: expected a number or 6 numbers (one per joint)"))
                })
            }
        }
    }

    pub(crate) fn finish(self) -> PyResult<()> {
        for key in self.dict.keys() {
            let name = key.str()?.to_string();
            if !self.known.contains(&name.as_str()) {
                return Err((self.invalid)(format!(
                    "{}: unknown key {name:?}; known keys: {}",
                    self.context,
                    self.known.join(", ")
                )));
            }
        }
        Ok(())
    }
}

/// The Python type name of `object`, for messages.
pub(crate) fn type_name(object: &Bound<'_, PyAny>) -> String {
    object.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "?".to_string())
}
