//! A [`SceneSpec`] validated into a [`Scene`]: names and kinds parsed here, every
//! physical value then checked against its range by [`Config::check`] (the ranges of
//! `limits`, the same check command-line overrides and branches go through), each
//! error naming the file, the key, the value and what is allowed; the method's table
//! validated straight into the solver's own parameters, defaults taken from them.

use super::*;

impl SceneSpec {
    /// Validates every value, naming the key and the allowed range on error.
    pub fn validate(&self, file: &str) -> Result<Scene, SceneError> {
        let bad = |key: &str, value: String, allowed: &str| SceneError::Value {
            file: file.to_string(),
            key: key.to_string(),
            value,
            allowed: allowed.to_string(),
        };
        let family: Family = self.packing.family.parse().map_err(|_| {
            bad(
                "packing.family",
                format!("\"{}\"", self.packing.family),
                crate::shape::FAMILY_NAMES,
            )
        })?;
        let polygon = self.polygon(family, file)?;
        if family == Family::Polygon
            && let Some(v) = &self.packing.eta
        {
            return Err(bad(
                "packing.eta",
                v.to_string(),
                "no η for a polygon (its shape is its vertices): remove the key",
            ));
        }
        let eta = match &self.packing.eta {
            None => family.default_eta(),
            Some(toml::Value::Float(v)) => *v,
            Some(toml::Value::Integer(v)) => *v as Real,
            Some(toml::Value::String(s)) => parse_eta(s)
                .map_err(|_| bad("packing.eta", format!("\"{s}\""), "a number, or \"eta0\""))?,
            Some(v) => return Err(bad("packing.eta", v.to_string(), "a number, or \"eta0\"")),
        };
        crate::limits::PARTICLES
            .check_as("packing.n", self.packing.n as Real)
            .map_err(|e| out_of_range(file, e))?;
        if self.packing.seed < 0 {
            return Err(bad(
                "packing.seed",
                self.packing.seed.to_string(),
                "a whole number ≥ 0",
            ));
        }
        let rmin = self.packing.rmin.unwrap_or(crate::packing::DEFAULT_RMIN);
        let pressure = self.material.pressure;
        let density = self.material.density;
        let method = self.method.validate(&bad)?;
        if self.phases.is_empty() {
            return Err(bad(
                "phase",
                "[]".into(),
                "at least one [[phase]] (compaction, then optionally shear)",
            ));
        }
        let phases = self
            .phases
            .iter()
            .enumerate()
            .map(|(i, p)| p.validate(i, &bad))
            .collect::<Result<Vec<_>, _>>()?;
        let scene = Scene {
            name: self.name.clone(),
            description: self.description.clone(),
            config: Config {
                family,
                eta,
                polygon,
                n: self.packing.n as usize,
                seed: self.packing.seed as u64,
                rmin,
                method,
                pressure,
                density,
                phases,
            },
        };
        scene.config.check().map_err(|e| out_of_range(file, e))?;
        Ok(scene)
    }
}

impl SceneSpec {
    /// `[packing.polygon]` validated: required for family polygon; with another family
    /// it is the polygon the explorer's family key can switch to. A bad vertex is named
    /// by its key `packing.polygon.vertices[i]`.
    fn polygon(&self, family: Family, file: &str) -> Result<Option<PolygonDef>, SceneError> {
        let value = |key: String, value: String, allowed: String| SceneError::Value {
            file: file.to_string(),
            key,
            value,
            allowed,
        };
        let Some(p) = &self.packing.polygon else {
            return if family == Family::Polygon {
                Err(value(
                    "packing.polygon".into(),
                    "(missing)".into(),
                    "family polygon needs [packing.polygon] with vertices = [[x, y], ...]".into(),
                ))
            } else {
                Ok(None)
            };
        };
        PolygonDef::new(&p.vertices, p.rounding)
            .map(Some)
            .map_err(|e| polygon_error(p, &e, file))
    }
}

/// A polygon's refusal as the scene file's error, naming the key (the vertex).
fn polygon_error(p: &PolygonInput, e: &PolygonError, file: &str) -> SceneError {
    let (key, value) = match (e, e.vertex()) {
        (_, Some(i)) => (
            format!("packing.polygon.vertices[{i}]"),
            format!("[{}, {}]", p.vertices[i][0], p.vertices[i][1]),
        ),
        (PolygonError::Rounding(r), None) => ("packing.polygon.rounding".into(), r.to_string()),
        _ => (
            "packing.polygon.vertices".into(),
            format!("{} vertices", p.vertices.len()),
        ),
    };
    SceneError::Value {
        file: file.to_string(),
        key,
        value,
        allowed: e.to_string(),
    }
}

/// A range error of [`Config::check`] as the scene file's error.
fn out_of_range(file: &str, e: crate::limits::OutOfRange) -> SceneError {
    SceneError::Value {
        file: file.to_string(),
        key: e.key,
        value: crate::limits::number(e.value),
        allowed: e.allowed,
    }
}

/// Builds the error of a value out of range: key, value, what is allowed.
type Bad<'a> = dyn Fn(&str, String, &str) -> SceneError + 'a;

impl MethodSpec {
    /// `[method]` validated into the solver's own parameters.
    fn validate(&self, bad: &Bad) -> Result<Method, SceneError> {
        Ok(match self.kind.as_str() {
            "cd" => {
                let d = CdParams::default();
                let s = self.cd.clone().unwrap_or_default();
                let max_iterations = s.max_iterations.unwrap_or(d.max_iterations as i64);
                crate::limits::CD_MAX_ITERATIONS
                    .check_as("method.cd.max_iterations", max_iterations as Real)
                    .map_err(|e| bad(&e.key, e.value.to_string(), &e.allowed))?;
                let p = CdParams {
                    dt: s.time_step.unwrap_or(d.dt),
                    tolerance: s.tolerance.unwrap_or(d.tolerance),
                    max_iterations: max_iterations as u32,
                    warm_start: s.warm_start.unwrap_or(d.warm_start),
                    overlap_budget: s.overlap_budget,
                    relaxation: s.relaxation.unwrap_or(d.relaxation),
                    split_correction: s.split_correction.unwrap_or(d.split_correction),
                    nncg: s.nncg.unwrap_or(d.nncg),
                    ..d
                };
                Method::Cd(p)
            }
            "md" => {
                let d = MdParams::default();
                let s = self.md.clone().unwrap_or_default();
                let stiffness = s.stiffness.unwrap_or(d.stiffness_ratio);
                let damping = s.damping.unwrap_or(d.damping_ratio);
                let ratio = s.tangential_ratio.unwrap_or(d.tangential_ratio);
                let frac = s.time_step_fraction.unwrap_or(d.time_step_fraction);
                Method::Md(MdParams {
                    stiffness_ratio: stiffness,
                    damping_ratio: damping,
                    tangential_ratio: ratio,
                    time_step_fraction: frac,
                    ..d
                })
            }
            other => {
                return Err(bad(
                    "method.kind",
                    format!("\"{other}\""),
                    "\"cd\" or \"md\"",
                ));
            }
        })
    }
}

impl PhaseSpec {
    /// `[[phase]]` number `i` validated; its effects validated too.
    fn validate(&self, i: usize, bad: &Bad) -> Result<Phase, SceneError> {
        let p = self;
        let key = |k: &str| format!("phase[{i}].{k}");
        let kind = match p.kind.as_str() {
            "compaction" => {
                if p.inertial_number.is_some() {
                    return Err(bad(
                        &key("inertial_number"),
                        format!("{:?}", p.inertial_number),
                        "only in a shear phase",
                    ));
                }
                PhaseKind::Compaction
            }
            "shear" => {
                let inertial_number = p.inertial_number.unwrap_or(1e-3);
                PhaseKind::Shear { inertial_number }
            }
            other => {
                return Err(bad(
                    &key("kind"),
                    format!("\"{other}\""),
                    "\"compaction\" or \"shear\"",
                ));
            }
        };
        let friction = p.effects.friction.as_ref().map(|f| Friction {
            particle: f.particle,
            wall: f.wall,
        });
        let gravity = p.effects.gravity.as_ref().map(|g| Gravity {
            acceleration: Vec2::new(g.x, g.y),
        });
        let damping = p.effects.damping.as_ref().map(|d| Damping { rate: d.rate });
        let e = &p.end;
        let de = EndCriteria::default();
        let max_steps = e.max_steps.unwrap_or(de.max_steps as i64);
        crate::limits::END_MAX_STEPS
            .check_as(&key("end.max_steps"), max_steps as Real)
            .map_err(|e| bad(&e.key, e.value.to_string(), &e.allowed))?;
        let vertical_strain = e.vertical_strain.unwrap_or(de.vertical_strain);
        let end = EndCriteria {
            kinetic_energy: e.kinetic_energy.unwrap_or(de.kinetic_energy),
            packing_fraction_change: e
                .packing_fraction_change
                .unwrap_or(de.packing_fraction_change),
            window: e.window.unwrap_or(de.window),
            vertical_strain,
            max_steps: max_steps as u64,
            max_time: e.max_time,
        };
        Ok(Phase {
            kind,
            effects: Effects {
                gravity,
                friction,
                wall_drives: true,
                damping,
            }
            .validated(),
            end,
        })
    }
}
