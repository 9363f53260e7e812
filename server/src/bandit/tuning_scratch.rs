//! Scratch parameter sweep (not committed).
#![allow(missing_docs)]
#[cfg(test)]
mod tests {
    use crate::bandit::*;
    use crate::bandit::spline::SplineParams;

    fn mean50(p: &BenchmarkParams, kind: PolicyKind) -> (f64, f64) {
        let mut p = p.clone();
        p.policies = vec![kind];
        let r = run(&p, &mut |_, _| {}).unwrap();
        let s = summary::summarise(&r);
        (s[0].mean_reward_table, s[0].mean_reward_long.unwrap_or(f64::NAN))
    }

    #[test]
    #[ignore]
    fn sweep() {
        let mut base = BenchmarkParams::one_dimensional();
        base.seed = 1;
        base.functions = 40;
        base.long_trials = 1000;
        base.long_trials = 0;
        base.functions = 20;
        base.functions = 20;
        for (w, n) in [(0.245, 0.1), (0.15, 0.1), (0.15, 0.0289), (0.2, 0.05), (0.12, 0.1)] {
            let mut p = base.clone();
            p.policy = PolicyParams::for_gp(1, w, n);
            p.policies = vec![PolicyKind::Cgb, PolicyKind::GpUcb];
            let t = std::time::Instant::now();
            let r = run(&p, &mut |_, _| {}).unwrap();
            let s = summary::summarise(&r);
            eprintln!("width {w} noise {n} ({:.1} s):\n{}", t.elapsed().as_secs_f64(), summary::markdown_table(&r, &s));
        }
    }
}
