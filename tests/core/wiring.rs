//! The front ends against the library: the force optimiser's particular
//! solutions against their formulas, and the node pipeline's contact forces
//! against the library's optimum of the same grasp and settings.

use crate::common;
use graspkit::forces::{optimize_forces, ForceSettings, ForceStatus, ParticularSolution};
use graspkit::model::contact::ContactType;
use graspkit::stream::{ContactInput, ContactSetInput, OptimizerStage};
use nalgebra::{DMatrix, DVector};

fn rel(a: &DVector<f64>, b: &DVector<f64>) -> f64 {
    (a - b).amax() / b.amax().max(f64::MIN_POSITIVE)
}

/// λ₀ of each particular solution is its documented formula, evaluated here
/// with nalgebra's own inverses: −G⁺w, −Kc Gᵀ (G Kc Gᵀ)⁻¹ w and
/// −Keq Gᵀ (G Keq Gᵀ)⁻¹ w with Keq = (Kc⁻¹ + J (Kq⁻¹ + S Kz⁻¹ Sᵀ) Jᵀ)⁻¹; each
/// balances the load, G λ₀ = −w.
#[test]
fn particular_solutions_are_their_formulas() {
    let (model, ws) = common::tripod_analysed();
    let w = DVector::from_column_slice(&[0.2, -0.1, -1.0, 5.0, -3.0, 2.0]);
    let g = &ws.grasp.g;
    let j = &ws.grasp.j;
    let s = model.synergies.s();
    let kc = model.kc_inv().clone().try_inverse().unwrap();
    let joint = model.kq_inv() + s * model.kz_inv() * s.transpose();
    let keq = (model.kc_inv() + j * joint * j.transpose())
        .try_inverse()
        .unwrap();
    let weighted = |k: &DMatrix<f64>| -> DVector<f64> {
        -(k * g.transpose() * (g * k * g.transpose()).try_inverse().unwrap() * &w)
    };
    let expected = [
        (
            ParticularSolution::PseudoInverse,
            -(g.clone().pseudo_inverse(1e-12).unwrap() * &w),
        ),
        (ParticularSolution::ContactStiffness, weighted(&kc)),
        (ParticularSolution::GraspStiffness, weighted(&keq)),
    ];
    for (particular, want) in expected {
        let sol = optimize_forces(
            &model,
            &ws,
            w.as_slice(),
            ForceSettings {
                particular,
                ..ForceSettings::default()
            },
        )
        .unwrap();
        assert!(
            rel(&sol.lambda0, &want) < 1e-9,
            "{particular:?}: {} vs {want}",
            sol.lambda0
        );
        assert!(
            rel(&(g * &sol.lambda0), &(-&w)) < 1e-9,
            "{particular:?} balances w"
        );
    }
}

/// The node's pipeline (SI, per-contact μ, its force settings) publishes the
/// library's optimum of the grasp it analysed: the same λ as `optimize_forces`
/// with the same settings on the pipeline's own model and workspace.
#[test]
fn node_forces_are_the_library_optimum() {
    let mut p = common::node_test_config().build_pipeline().unwrap();
    p.set_force_stage(Box::new(OptimizerStage::new()));
    let mus = [0.9, 0.5, 0.7];
    p.set_contacts(&ContactSetInput {
        // Two soft fingers and a hard one: with 4 synergies three soft fingers
        // cannot squeeze to fmin at this posture.
        contacts: ["thumb", "index", "middle"]
            .iter()
            .zip(mus)
            .zip([
                ContactType::SoftFinger,
                ContactType::SoftFinger,
                ContactType::HardFinger,
            ])
            .map(|((f, mu), kind)| ContactInput {
                finger: (*f).into(),
                link: 3,
                alpha: 1.0,
                kind,
                mu,
                offset: [0.0; 3],
            })
            .collect(),
        object_center: None,
        normals: None,
    })
    .unwrap();
    let mut optimal = 0;
    for w in [
        [0.0; 6],
        [0.1, 0.0, -1.0, 0.0, 0.0, 0.01],
        [0.02, -0.01, -0.5, 0.0004, -0.0002, 0.0001],
    ] {
        p.set_external_wrench(w).unwrap();
        let out = p.update().clone();
        let (model, ws) = p.grasp().unwrap();
        let settings = ForceSettings {
            contact_mu: Some(mus.to_vec()),
            ..p.settings().force_settings()
        };
        let sol = optimize_forces(model, ws, &w, settings).unwrap();
        if sol.status != ForceStatus::Optimal {
            assert!(out.contact_forces.is_empty(), "{w:?}: {:?}", sol.status);
            continue;
        }
        optimal += 1;
        check_forces(&out.contact_forces, &sol.lambda);
    }
    assert!(optimal > 0, "some load has optimal forces");
}

fn check_forces(node: &[[f64; 3]], lambda: &DVector<f64>) {
    assert_eq!(node.len(), 3);
    for (i, f) in node.iter().enumerate() {
        for a in 0..3 {
            let want = lambda[3 * i + a];
            assert!(
                (f[a] - want).abs() <= 1e-9 * lambda.amax(),
                "contact {i} force {a}: node {} vs library {want}",
                f[a]
            );
        }
    }
}
