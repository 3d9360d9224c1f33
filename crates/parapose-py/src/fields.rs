//! Plain-data arguments read from Python dicts: every key is read by name, and a key nobody read
//! is refused, naming it and the known keys.

use parapose_core::model::LEG_COUNT;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// `default` for `None` (or no argument); else the dict `object` read as `context` by `read` (given
/// the fields and `default`), the keys nobody read refused.
pub(crate) fn read_over_default<'py, T>(
    object: Option<&Bound<'py, PyAny>>,
    context: &'static str,
    invalid: fn(String) -> PyErr,
    default: T,
    read: impl FnOnce(&mut Fields<'py>, T) -> PyResult<T>,
) -> PyResult<T> {
    let Some(object) = object.filter(|o| !o.is_none()) else {
        return Ok(default);
    };
    let mut fields = Fields::new(object, context, invalid)?;
    let value = read(&mut fields, default)?;
    fields.finish()?;
    Ok(value)
}

/// The struct literal `Type { … }` read from the [`Fields`] `fields` over the value `default`, its
/// entries in the order written (the order keys are read and listed in refusals): `name` is the
/// float of key `"name"` (default `default.name`), `name = "key"` the float of another key, and
/// `name: expr` is given as it is.
macro_rules! floats_over {
    ($fields:ident, $default:ident, $ty:ident { $($body:tt)* }) => {
        $crate::fields::floats_over!(@entries $fields, $default, $ty, [] $($body)*)
    };
    (@entries $f:ident, $d:ident, $ty:ident, [$($done:tt)*] $(,)?) => {
        $ty { $($done)* }
    };
    (@entries $f:ident, $d:ident, $ty:ident, [$($done:tt)*] $field:ident: $value:expr $(, $($rest:tt)*)?) => {
        $crate::fields::floats_over!(@entries $f, $d, $ty, [$($done)* $field: $value,] $($($rest)*)?)
    };
    (@entries $f:ident, $d:ident, $ty:ident, [$($done:tt)*] $field:ident = $key:literal $(, $($rest:tt)*)?) => {
        $crate::fields::floats_over!(@entries $f, $d, $ty, [$($done)* $field: $f.float_or($key, $d.$field)?,] $($($rest)*)?)
    };
    (@entries $f:ident, $d:ident, $ty:ident, [$($done:tt)*] $field:ident $(, $($rest:tt)*)?) => {
        $crate::fields::floats_over!(@entries $f, $d, $ty, [$($done)* $field: $f.float_or(stringify!($field), $d.$field)?,] $($($rest)*)?)
    };
}
pub(crate) use floats_over;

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

    /// The value of `key` as a `T`, `None` when absent; refused as "`context.key`: expected
    /// `expected`" when it is not one.
    fn typed<T>(&mut self, key: &'static str, expected: &str) -> PyResult<Option<T>>
    where
        T: for<'a> FromPyObject<'a, 'py>,
    {
        let (context, invalid) = (self.context, self.invalid);
        self.item(key)?
            .map(|v| v.extract::<T>().map_err(|_| invalid(format!("{context}.{key}: expected {expected}"))))
            .transpose()
    }

    pub(crate) fn float(&mut self, key: &'static str) -> PyResult<Option<f64>> {
        self.typed(key, "a number")
    }

    pub(crate) fn float_or(&mut self, key: &'static str, default: f64) -> PyResult<f64> {
        Ok(self.float(key)?.unwrap_or(default))
    }

    pub(crate) fn seed(&mut self, key: &'static str) -> PyResult<Option<u64>> {
        self.typed(key, "an integer >= 0")
    }

    pub(crate) fn string(&mut self, key: &'static str) -> PyResult<Option<String>> {
        self.typed(key, "a string")
    }

    pub(crate) fn floats(&mut self, key: &'static str) -> PyResult<Option<Vec<f64>>> {
        self.typed(key, "a sequence of numbers")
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
