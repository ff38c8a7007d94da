//! The worked example of docs/design/autodiff.md, number by number.

use autodiff::check::{gradcheck, GradcheckOptions};
use autodiff::Tape;
use ndarray::arr0;

#[test]
fn worked_example_from_the_docs() {
    let mut t = Tape::<f64>::new();
    let w = t.leaf(arr0(0.5).into_dyn());
    let x = t.constant(arr0(2.0).into_dyn());
    let z = t.mul(w, x);
    let z = t.add_scalar(z, -0.5);
    let y = t.sigmoid(z);
    let target = t.constant(arr0(1.0).into_dyn());
    let loss = t.mse(y, target);
    assert_eq!(t.len(), 7); // w, x, mul, add_scalar, sigmoid, target, mse
    assert!((t.value(z)[[]] - 0.5).abs() < 1e-15);
    assert!((t.value(y)[[]] - 0.622459).abs() < 1e-6);
    assert!((t.value(loss)[[]] - 0.142537).abs() < 1e-6);
    let g = t.backward(loss);
    let dw = g.get(w).unwrap()[[]];
    // By hand: 2(y − t) · y(1 − y) · x.
    let yv = 1.0 / (1.0 + (-0.5f64).exp());
    assert!((dw - 2.0 * (yv - 1.0) * yv * (1.0 - yv) * 2.0).abs() < 1e-15);
    assert!((dw + 0.354894).abs() < 1e-6);
    assert!(g.get(x).is_none(), "constants get no gradient");

    let f = |t: &mut Tape<f64>, v: &[autodiff::Var]| {
        let x = t.constant(arr0(2.0).into_dyn());
        let z = t.mul(v[0], x);
        let z = t.add_scalar(z, -0.5);
        let y = t.sigmoid(z);
        let target = t.constant(arr0(1.0).into_dyn());
        t.mse(y, target)
    };
    let r = gradcheck(f, &[arr0(0.5).into_dyn()], &GradcheckOptions::default());
    assert!(r.passed(), "{r}");
}
