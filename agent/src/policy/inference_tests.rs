//! Inference tests: every available kernel against a naive f64 reference, kernel agreement, and the hierarchical
//! choice.

use super::synth::{random_hierarchical, random_mlp, SplitMix64};
use super::*;

const TOL: f64 = 1e-5;

/// Naive f64 forward pass straight from the file-layout tensors.
fn reference(mlp: &Mlp, obs: &[f32]) -> Vec<f64> {
    let mut x: Vec<f64> = match mlp.normaliser() {
        Some(n) => obs
            .iter()
            .zip(n.mean.iter().zip(&n.std))
            .map(|(&o, (&m, &s))| {
                ((o as f64 - m as f64) / s as f64).clamp(-(n.clip as f64), n.clip as f64)
            })
            .collect(),
        None => obs.iter().map(|&o| o as f64).collect(),
    };
    for l in 0..mlp.depth() {
        let Some(layer) = mlp.layer(l) else { break };
        let n_in = x.len();
        let mut y: Vec<f64> = layer
            .bias
            .iter()
            .enumerate()
            .map(|(o, &b)| {
                b as f64
                    + (0..n_in)
                        .map(|i| layer.weights[o * n_in + i] as f64 * x[i])
                        .sum::<f64>()
            })
            .collect();
        if l + 1 < mlp.depth() {
            for v in &mut y {
                *v = if *v > 0.0 { *v } else { v.exp_m1() };
            }
        }
        x = y;
    }
    x
}

fn kernels() -> Vec<Kernel> {
    Kernel::ALL
        .into_iter()
        .filter(|k| k.is_available())
        .collect()
}

fn random_obs(rng: &mut SplitMix64, n: usize, scale: f32) -> Vec<f32> {
    (0..n).map(|_| scale * rng.next_signed()).collect()
}

fn assert_close(got: &[f32], want: &[f64], what: &str) {
    assert_eq!(got.len(), want.len());
    for (i, (&g, &w)) in got.iter().zip(want).enumerate() {
        assert!(
            (g as f64 - w).abs() <= TOL * w.abs().max(1.0),
            "{what}[{i}]: {g} vs reference {w}"
        );
    }
}

#[test]
fn single_matches_f64_reference_on_random_inputs() {
    for (widths, normalise) in [
        (&[45, 512, 256, 128, 12][..], true),
        (&[45, 37, 33, 12][..], false),
        (&[3, 5][..], true),
    ] {
        let mut controller =
            Controller::single(random_mlp("actor", widths, normalise, 11).expect("valid"));
        let mut scratch = controller.scratch();
        let mut rng = SplitMix64::new(5);
        for kernel in kernels() {
            assert!(controller.set_kernel(kernel));
            for trial in 0..20 {
                // Large inputs reach the normaliser's clip; small ones the ELU's curved part.
                let obs = random_obs(&mut rng, widths[0], if trial % 2 == 0 { 10.0 } else { 0.5 });
                let mut action = vec![0.0; controller.act_dim()];
                assert_eq!(
                    controller.act(&obs, &mut scratch, &mut action),
                    Choice::Single
                );
                let want = reference(controller.actor().expect("single"), &obs);
                assert_close(&action, &want, &format!("{kernel:?} {widths:?}"));
            }
        }
    }
}

#[test]
fn hierarchical_matches_f64_reference_on_random_inputs() {
    let mut controller = random_hierarchical(45, &[512, 256, 128], 12, 3, 21).expect("valid");
    let mut scratch = controller.scratch();
    let mut rng = SplitMix64::new(9);
    let mut chosen = [0usize; 3];
    for kernel in kernels() {
        assert!(controller.set_kernel(kernel));
        for _ in 0..60 {
            let obs = random_obs(&mut rng, 45, 3.0);
            let mut action = vec![0.0; 12];
            let choice = controller.act(&obs, &mut scratch, &mut action);
            let logits = reference(controller.selector().expect("hierarchical"), &obs);
            let mut order: Vec<usize> = (0..logits.len()).collect();
            order.sort_by(|&a, &b| logits[b].total_cmp(&logits[a]));
            if logits[order[0]] - logits[order[1]] < 1e-4 {
                continue; // near tie: f32 may legitimately pick either
            }
            assert_eq!(
                choice,
                Choice::Skill(order[0]),
                "{kernel:?}: logits {logits:?}"
            );
            chosen[order[0]] += 1;
            assert_close(
                &action,
                &reference(&controller.skills()[order[0]], &obs),
                &format!("{kernel:?}"),
            );
        }
    }
    assert!(
        chosen.iter().filter(|&&c| c > 0).count() >= 2,
        "inputs only ever chose one skill: {chosen:?}"
    );
}

#[test]
fn simd_kernels_agree_with_portable() {
    let fast: Vec<Kernel> = kernels()
        .into_iter()
        .filter(|&k| k != Kernel::Portable)
        .collect();
    if fast.is_empty() {
        eprintln!("CPU lacks AVX2+FMA and AVX-512F: only the portable kernel exists here, nothing to compare");
        return;
    }
    for widths in [
        &[45, 512, 256, 128, 12][..],
        &[45, 31, 65, 12],
        &[1, 1],
        &[6, 17, 3],
    ] {
        let mut controller =
            Controller::single(random_mlp("actor", widths, true, 3).expect("valid"));
        let mut scratch = controller.scratch();
        let mut rng = SplitMix64::new(77);
        for _ in 0..50 {
            let obs = random_obs(&mut rng, widths[0], 4.0);
            let mut portable = vec![0.0; controller.act_dim()];
            assert!(controller.set_kernel(Kernel::Portable));
            controller.act(&obs, &mut scratch, &mut portable);
            let want: Vec<f64> = portable.iter().map(|&v| v as f64).collect();
            for &kernel in &fast {
                let mut got = vec![0.0; controller.act_dim()];
                assert!(controller.set_kernel(kernel));
                controller.act(&obs, &mut scratch, &mut got);
                assert_close(&got, &want, &format!("{kernel:?} vs portable {widths:?}"));
            }
        }
    }
}

#[test]
fn detected_kernel_is_the_controllers_default_and_runs() {
    let controller =
        Controller::single(random_mlp("actor", &[45, 64, 12], true, 8).expect("valid"));
    assert_eq!(controller.kernel(), Kernel::detect());
    assert!(controller.kernel().is_available());
}

/// Selector logit k = obs[k] (identity rows), skill k outputs the constant k + 1: the chosen skill is the index of
/// the largest of obs[0..K], and the action says which skill ran.
fn known_choice_controller(k: usize, hidden_identity: bool) -> Controller {
    let identity = |n_out: usize, n_in: usize| Layer {
        weights: (0..n_out * n_in)
            .map(|j| if j / n_in == j % n_in { 1.0 } else { 0.0 })
            .collect(),
        bias: vec![0.0; n_out],
    };
    let (widths, layers) = if hidden_identity {
        (vec![45, k, k], vec![identity(k, 45), identity(k, k)])
    } else {
        (vec![45, k], vec![identity(k, 45)])
    };
    let selector = Mlp::new("selector", widths, Activation::Elu, None, layers).expect("valid");
    let skills = (0..k)
        .map(|s| {
            let layer = Layer {
                weights: vec![0.0; 12 * 45],
                bias: vec![s as f32 + 1.0; 12],
            };
            Mlp::new(
                format!("skill{s}"),
                vec![45, 12],
                Activation::Elu,
                None,
                vec![layer],
            )
            .expect("valid")
        })
        .collect();
    Controller::hierarchical(selector, skills).expect("valid")
}

#[test]
fn hierarchical_runs_the_skill_with_the_largest_selector_logit() {
    for hidden in [false, true] {
        let mut controller = known_choice_controller(4, hidden);
        let mut scratch = controller.scratch();
        for kernel in kernels() {
            assert!(controller.set_kernel(kernel));
            for winner in 0..4 {
                // Positive logits so the hidden ELU layer is the identity too.
                let mut obs = vec![0.5; 45];
                obs[..4].copy_from_slice(&[1.0, 2.0, 3.0, 4.0]);
                obs.swap(winner, 3);
                let mut action = vec![0.0; 12];
                let choice = controller.act(&obs, &mut scratch, &mut action);
                assert_eq!(choice, Choice::Skill(winner), "{kernel:?} hidden={hidden}");
                assert!(
                    action.iter().all(|&a| a == winner as f32 + 1.0),
                    "skill {winner} did not act: {action:?}"
                );
            }
        }
    }
}

#[test]
fn hierarchical_constructor_checks_shapes() {
    let skill = |name: &str, out: usize| random_mlp(name, &[45, 8, out], false, 1).expect("valid");
    let selector = |k: usize| random_mlp("selector", &[45, 8, k], false, 2).expect("valid");
    assert!(Controller::hierarchical(selector(2), vec![skill("a", 12)]).is_err());
    assert!(Controller::hierarchical(selector(2), vec![skill("a", 12), skill("b", 11)]).is_err());
    assert!(Controller::hierarchical(selector(1), vec![]).is_err());
    assert!(Controller::hierarchical(selector(2), vec![skill("a", 12), skill("b", 12)]).is_ok());
}

#[test]
fn nan_observation_gives_nan_action_not_a_plausible_one() {
    let controller =
        Controller::single(random_mlp("actor", &[45, 32, 12], true, 4).expect("valid"));
    let mut obs = vec![0.1; 45];
    obs[7] = f32::NAN;
    let mut action = vec![0.0; 12];
    controller.act(&obs, &mut controller.scratch(), &mut action);
    assert!(action.iter().all(|a| a.is_nan()), "{action:?}");
}

#[test]
fn invalid_networks_are_refused_at_construction() {
    let layer = |n_out: usize, n_in: usize| Layer {
        weights: vec![0.1; n_out * n_in],
        bias: vec![0.0; n_out],
    };
    assert!(Mlp::new("m", vec![4], Activation::Elu, None, vec![]).is_err());
    assert!(Mlp::new("m", vec![4, 0], Activation::Elu, None, vec![layer(0, 4)]).is_err());
    assert!(Mlp::new("m", vec![4, 3], Activation::Elu, None, vec![layer(3, 5)]).is_err());
    assert!(Mlp::new("m", vec![4, 3, 2], Activation::Elu, None, vec![layer(3, 4)]).is_err());
    let norm = Normaliser {
        mean: vec![0.0; 4],
        std: vec![1.0; 4],
        clip: f32::NAN,
    };
    assert!(Mlp::new(
        "m",
        vec![4, 3],
        Activation::Elu,
        Some(norm),
        vec![layer(3, 4)]
    )
    .is_err());
    let mut nan = layer(3, 4);
    nan.bias[1] = f32::NAN;
    assert!(matches!(
        Mlp::new("m", vec![4, 3], Activation::Elu, None, vec![nan]),
        Err(PolicyError::NonFinite { index: 1, .. })
    ));
}
