//! CD against MD: the same scene run with both methods must give the same packing.

use grains::scene::{Method, Scene};
use grains::sim::Simulation;
use grains::solver::md::MdParams;

/// Compacts frictionless disks with the benchmark scene's compaction phase (CD time
/// step 2e-2, default tolerance) with N particles and the given method until its end
/// criterion; returns (ρ, Z, Z with walls, steps).
fn compact(n: usize, method: Method) -> (f64, f64, f64, u64) {
    let mut scene = Scene::builtin("biaxial").unwrap();
    scene.phases.truncate(1);
    scene.n = n;
    scene.method = method;
    let mut sim = Simulation::new(&scene).unwrap();
    sim.start_compaction();
    loop {
        let r = sim.step();
        assert!(
            !r.non_finite,
            "non-finite state with {}",
            scene.method.name()
        );
        if sim.phase().unwrap().done {
            break;
        }
    }
    assert!(!sim.phase().unwrap().capped, "compaction hit its step cap");
    let g = sim.gauges();
    (g.packing_fraction, g.z, g.z_with_walls, sim.world().step)
}

/// PROTOCOL §5 and issue 5: the same frictionless compaction (N = 500) with CD and with
/// MD at kn/p0 = 1e4 gives packing fractions within 0.01 and Z within 0.3. MD's grains
/// overlap by ~p0/kn = 1e-4 ⟨d⟩, so the two packings differ only by that softness and
/// by the dynamics that led to them.
#[test]
fn cd_and_md_compactions_agree_on_rho_and_z() {
    let cd = compact(500, Scene::builtin("biaxial").unwrap().method);
    let md = compact(
        500,
        Method::Md(MdParams {
            stiffness_ratio: 1e4,
            ..Default::default()
        }),
    );
    eprintln!(
        "CD: ρ {:.4} Z {:.3} (walls {:.3}) in {} steps",
        cd.0, cd.1, cd.2, cd.3
    );
    eprintln!(
        "MD: ρ {:.4} Z {:.3} (walls {:.3}) in {} steps",
        md.0, md.1, md.2, md.3
    );
    assert!((cd.0 - md.0).abs() < 0.01, "ρ: CD {} vs MD {}", cd.0, md.0);
    assert!((cd.1 - md.1).abs() < 0.3, "Z: CD {} vs MD {}", cd.1, md.1);
}

/// Regression (issue 15): the step report's effect mask is decided once from the
/// validated effects, so both methods report the same mask for the same scene — CD
/// used to report friction only when μ > 0 and MD whenever it was declared. A declared
/// friction with μ = 0 is no friction; gravity, damping and wall drives are reported
/// where declared.
#[test]
fn cd_and_md_report_the_same_effects_for_the_same_scene() {
    use grains::effect::EffectMask;
    let text = r#"
name = "masks"
[packing]
family = "A"
eta = 0.3
n = 40
[method]
kind = "cd"
[[phase]]
kind = "compaction"
[phase.effects]
friction = { particle = 0.0, wall = 0.0 }
gravity = { x = 0.0, y = -1.0 }
damping = { rate = 1.0 }
[[phase]]
kind = "shear"
[phase.effects]
friction = { particle = 0.5, wall = 0.0 }
"#;
    let cd = Scene::from_toml(text, "masks.toml").unwrap();
    let mut md = cd.clone();
    md.method = Method::Md(MdParams::default());
    let masks = |scene: &Scene| -> Vec<EffectMask> {
        let mut sim = Simulation::new(scene).unwrap();
        let mut out = Vec::new();
        for phase in scene.phases.clone() {
            sim.start_phase(phase);
            for _ in 0..3 {
                out.push(sim.step().effects);
            }
        }
        out
    };
    let (cd_masks, md_masks) = (masks(&cd), masks(&md));
    assert_eq!(
        cd_masks, md_masks,
        "CD and MD report different effect masks"
    );
    let compaction = cd_masks[0];
    assert!(
        !compaction.contains(EffectMask::FRICTION),
        "μ = 0 reported as friction"
    );
    for e in [
        EffectMask::GRAVITY,
        EffectMask::DAMPING,
        EffectMask::WALL_DRIVES,
    ] {
        assert!(compaction.contains(e), "{:?} missing", e.names());
    }
    let shear = cd_masks[3];
    assert_eq!(shear.names(), vec!["friction", "wall-drives"]);
}

/// A state no setting that suits the scene reaches — two grains overlapping by half a
/// diameter — is reported by the simulation as gone wrong with both methods, and the
/// run loop stops on it with a message naming the overlap and the knob.
#[test]
fn an_impossible_overlap_is_reported_as_a_run_gone_wrong() {
    use grains::sim::run::{StepError, Until, drive};
    for method in [
        Scene::builtin("biaxial").unwrap().method,
        Method::Md(MdParams::default()),
    ] {
        let mut scene = Scene::builtin("biaxial").unwrap();
        scene.n = 30;
        scene.method = method;
        let mut sim = Simulation::new(&scene).unwrap();
        sim.start_compaction();
        sim.step();
        assert_eq!(sim.trouble(), None, "a prepared packing is fine");
        let mut world = sim.world().clone();
        let (a, b) = (world.bodies.position[0], world.bodies.position[1]);
        let d = world.mean_diameter();
        // Body 1 moved onto body 0, half a diameter deep.
        let ra = world.bodies.shape[0].circumradius();
        let rb = world.bodies.shape[1].circumradius();
        let dir = (b - a).normalize();
        world.bodies.position[1] = a + dir * (ra + rb - 0.5 * d);
        let contacts = sim.contacts().clone();
        let phase = sim.phase().copied();
        sim.restore(world, contacts, phase);
        let e = drive::<_, String>(&mut sim, Until::steps(5), &mut []).unwrap_err();
        let grains::sim::run::DriveError::Step(e) = e else {
            panic!("a step error with {}", scene.method.name())
        };
        assert!(
            matches!(e, StepError::Overlap { overlap, .. } if overlap > 0.1),
            "{}: {e}",
            scene.method.name()
        );
        assert!(e.to_string().contains("--dt"), "{e}");
    }
}
