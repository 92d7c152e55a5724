//! Derived fields: arm fields computed from the factors, so that a study can sample independent
//! quantities and build the arm from them (a fixed reach split by a sampled share):
//!
//! ```json
//! "model": {
//!   "type": "flexible_arm",
//!   "constants": { "reach": "1.2 m" },
//!   "derived": { "L1": "L1_share * reach", "L2": "reach - L1" }
//! },
//! "factors": [ { "name": "L1_share", "min": 0.3, "max": 0.7 }, ... ]
//! ```
//!
//! An expression (parsed by the `exmex` crate: `+ - * / ^`, `sqrt`, `min`, `max`, `exp`, ...,
//! in SI) may name a constant, a factor (a factor that drives no field of its own, such as
//! `L1_share`, is a *variable*: named only here) or any numeric field of the arm: its value in the
//! design, whether fixed, sampled or itself derived. Derived fields are computed in dependency
//! order after the factors are set; a cycle is refused. Every derived value is checked against
//! its field's range before the run, at every corner of the box of the factors it depends on
//! and at [`INTERIOR_PROBES`] Sobol points inside it.

use std::collections::BTreeMap;

use exmex::prelude::*;
use serde::Serialize;
use serde_json::Value;

use super::json::Obj;
use super::{FactorSpec, StudyError};
use crate::model::ArmParams;
use crate::sampling::SobolPoints;
use crate::units::Quantity;

/// Interior points of the factor box at which [`Derivations`] are checked besides its corners
/// (a corner check is exact for expressions monotone in each factor; these catch the others).
pub const INTERIOR_PROBES: usize = 1024;

/// Most names one expression may read (its inputs are gathered on the stack).
const MAX_INPUTS: usize = 16;

/// Most factors whose box corners are enumerated (2^12 = 4096 corners); above it only the
/// interior probes and the per-design check remain.
const MAX_CORNER_FACTORS: usize = 12;

/// Where one name of an expression takes its value.
#[derive(Clone, Debug, PartialEq)]
enum Input {
    Constant(f64),
    /// A factor, by position in the study's factors.
    Factor(usize),
    /// A numeric arm field, read from the design (fixed, sampled or derived before).
    Field(String),
}

/// One derived field.
#[derive(Clone, Debug)]
pub struct DerivedField {
    /// The arm field it sets.
    pub field: String,
    /// The expression as written.
    pub expression: String,
    compiled: FlatEx<f64>,
    /// One per name of `compiled.var_names()` (exmex orders them alphabetically).
    inputs: Vec<Input>,
}

/// A study's constants and derived fields, the fields in evaluation order.
#[derive(Clone, Debug, Default)]
pub struct Derivations {
    pub constants: BTreeMap<String, f64>,
    pub fields: Vec<DerivedField>,
}

impl Serialize for Derivations {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.definition().serialize(s)
    }
}

/// The `model.constants` and `model.derived` of a study file, read before the factors (which
/// need to know the names the expressions use).
pub(super) struct Written {
    constants: BTreeMap<String, f64>,
    fields: Vec<(String, String, FlatEx<f64>)>,
}

impl Written {
    /// Reads `model.constants` (name -> a number in SI or a string with a unit, "1.2 m") and
    /// `model.derived` (field -> expression) of an arm model.
    pub fn parse(model: &Obj) -> Result<Written, StudyError> {
        let mut constants = BTreeMap::new();
        if let Some(value) = model.get("constants") {
            let path = model.child_path("constants");
            let obj = value
                .as_object()
                .ok_or_else(|| StudyError::at(&path, value, "expected an object of name: value"))?;
            for (name, v) in obj {
                let at = format!("{path}.{name}");
                check_name(name, &at)?;
                if ArmParams::NUMERIC_FIELDS.contains(&name.as_str()) {
                    return Err(StudyError::new(format!(
                        "{at}: \"{name}\" is a field of the arm; set it in model.fixed, or give the constant another name"
                    )));
                }
                constants.insert(name.clone(), constant_value(v, &at)?);
            }
        }
        let mut fields = Vec::new();
        if let Some(value) = model.get("derived") {
            let path = model.child_path("derived");
            let obj = value.as_object().ok_or_else(|| {
                StudyError::at(&path, value, "expected an object of field: expression")
            })?;
            for (field, v) in obj {
                let at = format!("{path}.{field}");
                if !ArmParams::NUMERIC_FIELDS.contains(&field.as_str()) {
                    return Err(StudyError::new(format!(
                        "{at}: \"{field}\" is not a numeric field of the arm; allowed: {}",
                        ArmParams::NUMERIC_FIELDS.join(", ")
                    )));
                }
                let text = v.as_str().ok_or_else(|| {
                    StudyError::at(
                        &at,
                        v,
                        "expected an expression as a string, e.g. \"reach - L1\"",
                    )
                })?;
                let compiled = exmex::parse::<f64>(text).map_err(|e| {
                    StudyError::new(format!("{at}: \"{text}\" is not an expression: {e}"))
                })?;
                if compiled.var_names().len() > MAX_INPUTS {
                    return Err(StudyError::new(format!(
                        "{at}: \"{text}\" reads {} names; at most {MAX_INPUTS} are allowed",
                        compiled.var_names().len()
                    )));
                }
                fields.push((field.clone(), text.to_string(), compiled));
            }
        }
        Ok(Written { constants, fields })
    }

    /// Whether an expression reads `name` (a factor that drives no field must be one of these).
    pub fn reads(&self, name: &str) -> bool {
        self.fields
            .iter()
            .any(|(_, _, c)| c.var_names().iter().any(|v| v == name))
    }

    pub fn is_empty(&self) -> bool {
        self.constants.is_empty() && self.fields.is_empty()
    }

    /// Resolves every name, orders the fields by dependency and checks every derived value
    /// against its field's range over the factor box (`fixed`: the study's fixed settings).
    pub fn resolve(
        self,
        factors: &[FactorSpec],
        fixed: &ArmParams,
    ) -> Result<Derivations, StudyError> {
        let mut resolved: Vec<DerivedField> = Vec::with_capacity(self.fields.len());
        for (field, expression, compiled) in self.fields {
            let at = format!("model.derived.{field}");
            if let Some(f) = factors.iter().find(|f| f.field.as_deref() == Some(&field)) {
                return Err(StudyError::new(format!(
                    "{at}: factor \"{}\" already varies {field}; a field is fixed, a factor or derived, not two of them",
                    f.name
                )));
            }
            let inputs = compiled
                .var_names()
                .iter()
                .map(|name| {
                    if let Some(v) = self.constants.get(name) {
                        Ok(Input::Constant(*v))
                    } else if let Some(i) = factors.iter().position(|f| &f.name == name) {
                        Ok(Input::Factor(i))
                    } else if ArmParams::NUMERIC_FIELDS.contains(&name.as_str()) {
                        Ok(Input::Field(name.clone()))
                    } else {
                        Err(StudyError::new(format!(
                            "{at}: \"{expression}\" names \"{name}\", which is not a constant (model.constants), a factor or a field of the arm"
                        )))
                    }
                })
                .collect::<Result<Vec<_>, _>>()?;
            resolved.push(DerivedField {
                field,
                expression,
                compiled,
                inputs,
            });
        }
        let derivations = Derivations {
            constants: self.constants,
            fields: dependency_order(resolved)?,
        };
        derivations.check_ranges(factors, fixed)?;
        Ok(derivations)
    }
}

fn check_name(name: &str, at: &str) -> Result<(), StudyError> {
    let mut chars = name.chars();
    let ok = chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
        // exmex reads these as Euler's number, pi and tau.
        && !["e", "E", "PI", "TAU"].contains(&name);
    if ok {
        Ok(())
    } else {
        Err(StudyError::new(format!(
            "{at}: \"{name}\" is not allowed as a name; use letters, digits and _ (not starting with a digit), other than e, E, PI and TAU"
        )))
    }
}

/// A constant: a number (SI) or a number with a unit of any quantity flexsa knows ("1.2 m",
/// "500 g"), converted to SI.
fn constant_value(v: &Value, at: &str) -> Result<f64, StudyError> {
    if let Some(x) = v.as_f64().filter(|x| x.is_finite()) {
        return Ok(x);
    }
    let text = v.as_str().ok_or_else(|| {
        StudyError::at(
            at,
            v,
            "expected a number (SI) or a string such as \"1.2 m\"",
        )
    })?;
    Quantity::ALL
        .iter()
        .find_map(|q| crate::units::parse_quantity(text, *q).ok())
        .ok_or_else(|| {
            StudyError::new(format!(
                "{at}: \"{text}\" is not a number with a unit flexsa knows (e.g. \"1.2 m\", \"500 g\")"
            ))
        })
}

/// Orders `fields` so that each comes after the derived fields it reads; a cycle is an error
/// naming it.
fn dependency_order(fields: Vec<DerivedField>) -> Result<Vec<DerivedField>, StudyError> {
    let index = |name: &str| fields.iter().position(|f| f.field == name);
    let reads: Vec<Vec<usize>> = fields
        .iter()
        .map(|f| {
            f.inputs
                .iter()
                .filter_map(|i| match i {
                    Input::Field(name) => index(name),
                    _ => None,
                })
                .collect()
        })
        .collect();
    // Depth-first, in the order written: 0 unvisited, 1 on the path, 2 placed.
    let mut state = vec![0u8; fields.len()];
    let mut order = Vec::with_capacity(fields.len());
    fn visit(
        i: usize,
        reads: &[Vec<usize>],
        state: &mut [u8],
        order: &mut Vec<usize>,
        path: &mut Vec<usize>,
    ) -> Result<(), Vec<usize>> {
        match state[i] {
            2 => return Ok(()),
            1 => {
                let start = path.iter().position(|&p| p == i).expect("on the path");
                let mut cycle = path[start..].to_vec();
                cycle.push(i);
                return Err(cycle);
            }
            _ => {}
        }
        state[i] = 1;
        path.push(i);
        for &j in &reads[i] {
            visit(j, reads, state, order, path)?;
        }
        path.pop();
        state[i] = 2;
        order.push(i);
        Ok(())
    }
    for i in 0..fields.len() {
        visit(i, &reads, &mut state, &mut order, &mut Vec::new()).map_err(|cycle| {
            let names: Vec<&str> = cycle.iter().map(|&k| fields[k].field.as_str()).collect();
            StudyError::new(format!(
                "model.derived: the fields {} depend on each other in a cycle; derive one of them from factors or constants only",
                names.join(" -> ")
            ))
        })?;
    }
    let mut slots: Vec<Option<DerivedField>> = fields.into_iter().map(Some).collect();
    Ok(order
        .into_iter()
        .map(|i| slots[i].take().expect("each once"))
        .collect())
}

impl Derivations {
    pub fn is_empty(&self) -> bool {
        self.fields.is_empty()
    }

    /// Whether `field` is derived.
    pub fn derives(&self, field: &str) -> bool {
        self.fields.iter().any(|f| f.field == field)
    }

    /// Sets every derived field of `params` (whose factors are already set) from the design's
    /// factor values `x` (SI, factor order); the error names the field, its expression and the
    /// value it gave.
    pub fn apply(&self, params: &mut ArmParams, x: &[f64]) -> Result<(), String> {
        self.apply_except(params, x, &|_| false)
    }

    /// As [`Derivations::apply`], leaving the fields `given` names as they are (a design typed
    /// with `flexsa simulate --set`, which may give a derived field directly).
    pub fn apply_except(
        &self,
        params: &mut ArmParams,
        x: &[f64],
        given: &dyn Fn(&str) -> bool,
    ) -> Result<(), String> {
        for f in self.fields.iter().filter(|f| !given(&f.field)) {
            let mut values = [0.0; MAX_INPUTS];
            for (slot, input) in values.iter_mut().zip(&f.inputs) {
                *slot = match input {
                    Input::Constant(v) => *v,
                    Input::Factor(i) => x[*i],
                    Input::Field(name) => params.get_value(name).unwrap_or(f64::NAN),
                };
            }
            let value = f
                .compiled
                .eval(&values[..f.inputs.len()])
                .map_err(|e| format!("derived {} = {}: {e}", f.field, f.expression))?;
            params.set_value(&f.field, value).map_err(|e| {
                format!("derived {} = {} gives {value}: {e}", f.field, f.expression)
            })?;
        }
        Ok(())
    }

    /// The derived fields' values of a design, in evaluation order.
    pub fn values<'a>(&'a self, params: &'a ArmParams) -> impl Iterator<Item = (&'a str, f64)> {
        self.fields.iter().map(|f| {
            (
                f.field.as_str(),
                params.get_value(&f.field).unwrap_or(f64::NAN),
            )
        })
    }

    /// `model.constants` and `model.derived` as a study file writes them (SI; the fields in
    /// evaluation order, which reads back to the same order).
    pub fn definition(&self) -> Value {
        let derived: serde_json::Map<String, Value> = self
            .fields
            .iter()
            .map(|f| (f.field.clone(), Value::from(f.expression.clone())))
            .collect();
        serde_json::json!({ "constants": self.constants, "derived": derived })
    }

    /// Checks every derived value against its field's range at the corners of the box of the
    /// factors the derivations read (the others at their medians) and at [`INTERIOR_PROBES`]
    /// Sobol points of it. A factor read by an expression needs a bounded distribution.
    fn check_ranges(&self, factors: &[FactorSpec], fixed: &ArmParams) -> Result<(), StudyError> {
        if self.fields.is_empty() {
            return Ok(());
        }
        // The factors the derivations read, directly or through a field a factor drives.
        let read: Vec<usize> = (0..factors.len())
            .filter(|&i| {
                self.fields.iter().any(|f| {
                    f.inputs.iter().any(|input| match input {
                        Input::Factor(j) => *j == i,
                        Input::Field(name) => factors[i].field.as_deref() == Some(name),
                        Input::Constant(_) => false,
                    })
                })
            })
            .collect();
        let mut bounds = Vec::with_capacity(read.len());
        for &i in &read {
            let f = &factors[i];
            let b = f.distribution.bounds().ok_or_else(|| {
                StudyError::new(format!(
                    "factors ({}): model.derived reads it, so it needs a bounded distribution (uniform, log_uniform, triangular or truncated_normal) for its derived values to be checked",
                    f.name
                ))
            })?;
            bounds.push(b);
        }
        let medians = factors
            .iter()
            .map(FactorSpec::median)
            .collect::<Result<Vec<f64>, _>>()?;
        let probe = |unit: &[f64]| -> Result<(), StudyError> {
            let mut x = medians.clone();
            for (k, &i) in read.iter().enumerate() {
                let (lo, hi) = bounds[k];
                // The ends exactly, so that a message names the bound as written.
                x[i] = match unit[k] {
                    0.0 => lo,
                    1.0 => hi,
                    u => lo + u * (hi - lo),
                };
            }
            let mut params = fixed.clone();
            for (f, v) in factors.iter().zip(&x) {
                if let Some(field) = &f.field {
                    params
                        .set_value(field, *v)
                        .map_err(|e| StudyError::new(e.to_string()))?;
                }
            }
            self.apply(&mut params, &x).map_err(|e| {
                let at: Vec<String> = read
                    .iter()
                    .map(|&i| format!("{} = {}", factors[i].name, x[i]))
                    .collect();
                StudyError::new(format!(
                    "model.derived: at {} (within the factors' ranges) the {e}; narrow the factors' ranges or change the expression",
                    at.join(", ")
                ))
            })
        };
        if read.len() <= MAX_CORNER_FACTORS {
            for corner in 0..1usize << read.len() {
                let unit: Vec<f64> = (0..read.len()).map(|k| (corner >> k & 1) as f64).collect();
                probe(&unit)?;
            }
        }
        if !read.is_empty() {
            let mut points =
                SobolPoints::new(read.len(), None).map_err(|e| StudyError::new(e.to_string()))?;
            for _ in 0..INTERIOR_PROBES {
                let p = points.next_point().expect("fewer than 2^32 points");
                let unit: Vec<f64> = p.iter().map(|&u| crate::sampling::to_unit(u)).collect();
                probe(&unit)?;
            }
        } else {
            probe(&[])?;
        }
        Ok(())
    }
}
