//! A [`SceneSpec`] validated into a [`Scene`]: every value checked against its range,
//! each error naming the key, the value and what is allowed; the method's table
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
        let eta = match &self.packing.eta {
            None => family.default_eta(),
            Some(toml::Value::Float(v)) => *v,
            Some(toml::Value::Integer(v)) => *v as Real,
            Some(toml::Value::String(s)) => parse_eta(s)
                .map_err(|_| bad("packing.eta", format!("\"{s}\""), "a number, or \"eta0\""))?,
            Some(v) => return Err(bad("packing.eta", v.to_string(), "a number, or \"eta0\"")),
        };
        if !family.accepts(eta) {
            return Err(bad(
                "packing.eta",
                format!("{eta}"),
                &format!(
                    "for family {} ({}): {}",
                    family.name(),
                    family.letter(),
                    family.eta_range_text()
                ),
            ));
        }
        Shape::new(family, eta, 1.0)
            .map_err(|e| bad("packing.eta", format!("{eta}"), &e.to_string()))?;
        if !(1..=10_000_000).contains(&self.packing.n) {
            return Err(bad(
                "packing.n",
                self.packing.n.to_string(),
                "a whole number from 1 to 10000000",
            ));
        }
        if self.packing.seed < 0 {
            return Err(bad(
                "packing.seed",
                self.packing.seed.to_string(),
                "a whole number ≥ 0",
            ));
        }
        let rmin = self.packing.rmin.unwrap_or(crate::packing::DEFAULT_RMIN);
        if !(rmin.is_finite() && rmin > 0.0) {
            return Err(bad("packing.rmin", rmin.to_string(), "a positive length"));
        }
        let positive = |key: &str, v: Real| positive(&bad, key, v);
        let pressure = positive("material.pressure", self.material.pressure)?;
        let density = positive("material.density", self.material.density)?;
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
        Ok(Scene {
            name: self.name.clone(),
            description: self.description.clone(),
            config: Config {
                family,
                eta,
                n: self.packing.n as usize,
                seed: self.packing.seed as u64,
                rmin,
                method,
                pressure,
                density,
                phases,
            },
        })
    }
}

/// Builds the error of a value out of range: key, value, what is allowed.
type Bad<'a> = dyn Fn(&str, String, &str) -> SceneError + 'a;

/// The value if it is finite and positive, else the error naming `key`.
fn positive(bad: &Bad, key: &str, v: Real) -> Result<Real, SceneError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(bad(key, v.to_string(), "a positive number"))
    }
}

impl MethodSpec {
    /// `[method]` validated into the solver's own parameters.
    fn validate(&self, bad: &Bad) -> Result<Method, SceneError> {
        let positive = |key: &str, v: Real| positive(bad, key, v);
        Ok(match self.kind.as_str() {
            "cd" => {
                let d = CdParams::default();
                let s = self.cd.clone().unwrap_or_default();
                let max_iterations = s.max_iterations.unwrap_or(d.max_iterations as i64);
                let most = crate::solver::cd::MAX_ITERATIONS;
                if !(1..=most as i64).contains(&max_iterations) {
                    return Err(bad(
                        "method.cd.max_iterations",
                        max_iterations.to_string(),
                        &format!("a whole number from 1 to {most}"),
                    ));
                }
                let p = CdParams {
                    dt: s.time_step.unwrap_or(d.dt),
                    tolerance: s.tolerance.unwrap_or(d.tolerance),
                    max_iterations: max_iterations as u32,
                    warm_start: s.warm_start.unwrap_or(d.warm_start),
                    overlap_budget: s.overlap_budget,
                    ..d
                };
                // The ranges are the solver's own (`CdParams::check`).
                p.check().map_err(|e| {
                    bad(
                        &format!("method.cd.{}", e.key),
                        e.value.to_string(),
                        &e.allowed,
                    )
                })?;
                Method::Cd(p)
            }
            "md" => {
                let d = MdParams::default();
                let s = self.md.clone().unwrap_or_default();
                let stiffness = positive(
                    "method.md.stiffness",
                    s.stiffness.unwrap_or(d.stiffness_ratio),
                )?;
                if stiffness < 1e2 {
                    return Err(bad(
                        "method.md.stiffness",
                        stiffness.to_string(),
                        "kn/p0 ≥ 100 (the benchmark asks ≥ 1000)",
                    ));
                }
                let damping = s.damping.unwrap_or(d.damping_ratio);
                if !(0.0..1.0).contains(&damping) {
                    return Err(bad(
                        "method.md.damping",
                        damping.to_string(),
                        "a fraction of critical damping in [0, 1)",
                    ));
                }
                let ratio = positive(
                    "method.md.tangential_ratio",
                    s.tangential_ratio.unwrap_or(d.tangential_ratio),
                )?;
                let frac = positive(
                    "method.md.time_step_fraction",
                    s.time_step_fraction.unwrap_or(d.time_step_fraction),
                )?;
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
        let positive = |key: &str, v: Real| positive(bad, key, v);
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
                if !(inertial_number.is_finite() && inertial_number > 0.0 && inertial_number <= 1.0)
                {
                    return Err(bad(
                        &key("inertial_number"),
                        inertial_number.to_string(),
                        "a number in (0, 1] (quasi-static: ≤ 1e-3)",
                    ));
                }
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
        let friction = match &p.effects.friction {
            None => None,
            Some(f) => {
                for (k, v) in [("particle", f.particle), ("wall", f.wall)] {
                    if !(v.is_finite() && (0.0..=10.0).contains(&v)) {
                        return Err(bad(
                            &key(&format!("effects.friction.{k}")),
                            v.to_string(),
                            "a friction coefficient in [0, 10]",
                        ));
                    }
                }
                Some(Friction {
                    particle: f.particle,
                    wall: f.wall,
                })
            }
        };
        let gravity = match &p.effects.gravity {
            None => None,
            Some(g) => {
                if !(g.x.is_finite() && g.y.is_finite()) {
                    return Err(bad(
                        &key("effects.gravity"),
                        format!("({}, {})", g.x, g.y),
                        "finite components",
                    ));
                }
                Some(Gravity {
                    acceleration: Vec2::new(g.x, g.y),
                })
            }
        };
        let damping = match &p.effects.damping {
            None => None,
            Some(d) => Some(Damping {
                rate: positive(&key("effects.damping.rate"), d.rate)?,
            }),
        };
        let e = &p.end;
        let de = EndCriteria::default();
        let max_steps = e.max_steps.unwrap_or(de.max_steps as i64);
        if max_steps < 1 {
            return Err(bad(
                &key("end.max_steps"),
                max_steps.to_string(),
                "a whole number ≥ 1",
            ));
        }
        let vertical_strain = e.vertical_strain.unwrap_or(de.vertical_strain);
        if !(vertical_strain > 0.0 && vertical_strain < 0.9) {
            return Err(bad(
                &key("end.vertical_strain"),
                vertical_strain.to_string(),
                "a strain in (0, 0.9)",
            ));
        }
        let end = EndCriteria {
            kinetic_energy: positive(
                &key("end.kinetic_energy"),
                e.kinetic_energy.unwrap_or(de.kinetic_energy),
            )?,
            packing_fraction_change: positive(
                &key("end.packing_fraction_change"),
                e.packing_fraction_change
                    .unwrap_or(de.packing_fraction_change),
            )?,
            window: positive(&key("end.window"), e.window.unwrap_or(de.window))?,
            vertical_strain,
            max_steps: max_steps as u64,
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
