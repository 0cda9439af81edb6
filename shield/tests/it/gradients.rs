//! The learned layer's hand-written gradients against central finite differences.

use ndarray::Array2;
use rand::RngExt;
use rand_pcg::Pcg64Mcg;
use safegpt_shield::learned::agent::{actor_loss, critic_loss, segment_softmax};
use safegpt_shield::learned::mlp::Mlp;

fn rng() -> Pcg64Mcg {
    Pcg64Mcg::new(0x05af_e9e7)
}

fn random(rows: usize, cols: usize, r: &mut Pcg64Mcg) -> Array2<f64> {
    Array2::from_shape_fn((rows, cols), |_| r.random::<f64>() * 2.0 - 1.0)
}

/// Compares `analytic` with central differences of `loss` over every weight of `net`.
fn check(net: &Mlp, analytic: &Mlp, loss: impl Fn(&Mlp) -> f64) {
    let h = 1e-6;
    let grads = analytic.flat();
    let n = grads.len();
    let mut worst: f64 = 0.0;
    for (i, &g) in grads.iter().enumerate() {
        let mut plus = net.clone();
        *plus.flat_mut()[i] += h;
        let mut minus = net.clone();
        *minus.flat_mut()[i] -= h;
        let numeric = (loss(&plus) - loss(&minus)) / (2.0 * h);
        let err = (numeric - g).abs() / (1e-4 + numeric.abs().max(g.abs()));
        worst = worst.max(err);
        assert!(
            err < 1e-4,
            "weight {i} of {n}: analytic {g:.9e}, numeric {numeric:.9e}"
        );
    }
    assert!(
        grads.iter().any(|g| g.abs() > 1e-6),
        "gradient is not all zero"
    );
    assert!(worst < 1e-4);
}

#[test]
fn mlp_backward_matches_finite_differences() {
    let mut r = rng();
    for rows in [3, 40] {
        // 3 rows take the plain-loop path, 40 the matrix-product path.
        let net = Mlp::new(7, 5, 3, &mut r);
        let x = random(rows, 7, &mut r);
        let upstream = random(rows, 3, &mut r);
        let act = net.forward(x.view());
        let grad = net.backward(x.view(), &act, upstream.view());
        check(&net, &grad, |n| (&n.predict(x.view()) * &upstream).sum());
    }
}

#[test]
fn both_forward_paths_agree() {
    let mut r = rng();
    let net = Mlp::new(6, 4, 2, &mut r);
    let x = random(40, 6, &mut r);
    let all = net.predict(x.view());
    for i in 0..40 {
        let one = net.predict(x.slice(ndarray::s![i..i + 1, ..]));
        for k in 0..2 {
            assert!((one[[0, k]] - all[[i, k]]).abs() < 1e-12);
        }
    }
}

#[test]
fn critic_loss_gradient_matches_finite_differences() {
    let mut r = rng();
    let net = Mlp::new(6, 8, 3, &mut r);
    let x = random(10, 6, &mut r);
    let y = random(10, 3, &mut r);
    let (_, grad) = critic_loss(&net, x.view(), y.view());
    check(&net, &grad, |n| critic_loss(n, x.view(), y.view()).0);
}

#[test]
fn actor_loss_gradient_matches_finite_differences() {
    let mut r = rng();
    let actor = Mlp::new(13, 6, 1, &mut r);
    let mut x = random(9, 13, &mut r);
    // Column 12 marks the GPT's proposal: one per segment.
    for i in 0..9 {
        x[[i, 12]] = if i == 1 || i == 4 || i == 8 { 1.0 } else { 0.0 };
    }
    let segments = [(0, 3), (3, 5), (5, 9)];
    let scores: Vec<f64> = (0..9).map(|_| r.random::<f64>() * 4.0 - 2.0).collect();
    for (entropy, prior) in [(0.0, 0.0), (0.05, 0.0), (0.02, 3.0)] {
        let (_, grad) = actor_loss(&actor, x.view(), &segments, &scores, entropy, prior);
        check(&actor, &grad, |a| {
            actor_loss(a, x.view(), &segments, &scores, entropy, prior).0
        });
    }
}

#[test]
fn segment_softmax_normalises_each_segment() {
    let p = segment_softmax(&[1.0, 2.0, 3.0, 1000.0, 1000.0], &[(0, 3), (3, 5)]);
    assert!((p[0] + p[1] + p[2] - 1.0).abs() < 1e-12);
    assert!((p[3] - 0.5).abs() < 1e-12 && (p[4] - 0.5).abs() < 1e-12);
    assert!(p[2] > p[1] && p[1] > p[0]);
}
