use flexsa::model::*;
#[test]
fn look() {
    for (l, t, w) in [(0.8, 0.0025, 0.055), (0.2, 0.004, 0.07)] {
        let mut p = ArmParams::default();
        for k in ["1", "2"] {
            p.set_value(&format!("L{k}"), l).unwrap();
            p.set_value(&format!("T{k}"), t).unwrap();
            p.set_value(&format!("W{k}"), w).unwrap();
        }
        let arm = ArmDynamics::new(&p).unwrap();
        for th2 in [0.0, 1.57] {
            let mut q = vec![0.0; 6];
            q[1] = th2;
            let m = arm.mass_matrix(&q);
            let k = arm.stiffness_matrix();
            let mf = m.view((2, 2), (4, 4)).into_owned();
            let kf = k.view((2, 2), (4, 4)).into_owned();
            let lm = mf.cholesky().unwrap().l();
            let li = lm.try_inverse().unwrap();
            let a = &li * kf * li.transpose();
            let mut ev: Vec<f64> = a
                .symmetric_eigen()
                .eigenvalues
                .iter()
                .map(|x| x.sqrt())
                .collect();
            ev.sort_by(f64::total_cmp);
            println!(
                "L {l} th2 {th2}: coupled w {:?}, cantilever {:?}",
                ev,
                arm.cantilever_frequencies(0)
            );
        }
    }
}
