//! Prints ask timing and search statistics for the benchmark's data sets (a quick look, not a benchmark).
#[path = "../benches/learner.rs"]
#[allow(dead_code)]
mod bench;
fn main() {
    for d in [1usize, 6] {
        for n in [50usize, 100, 500, 1000] {
            let l = bench::learner_with_samples(d, n, 1);
            let t = std::time::Instant::now();
            let s = l.ask();
            println!(
                "d{d} n{n}: {:.1} ms, starts {} steps {} evals {} hessians {} maxima {} conv {} merit {:.6}",
                t.elapsed().as_secs_f64() * 1e3,
                s.stats.starts,
                s.stats.steps,
                s.stats.evaluations,
                s.stats.curvatures,
                s.maxima,
                s.candidates.iter().filter(|m| m.converged).count(),
                s.merit
            );
        }
    }
}
