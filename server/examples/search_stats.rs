//! Prints ask timing and search statistics for the benchmark's data sets (a quick look, not a benchmark).
//!
//! `search_stats` runs every set; `search_stats D N [REPEAT]` runs one (d = D, N samples), REPEAT
//! times, for profilers.
#[path = "../benches/learner.rs"]
#[allow(dead_code)]
mod bench;
fn main() {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("D N [REPEAT] are numbers"))
        .collect();
    let sets: Vec<(usize, usize)> = match args[..] {
        [d, n, ..] => vec![(d, n)],
        _ => [1usize, 6]
            .iter()
            .flat_map(|&d| [50usize, 100, 500, 1000].map(|n| (d, n)))
            .collect(),
    };
    let repeat = args.get(2).copied().unwrap_or(1);
    for (d, n) in sets {
        let l = bench::learner_with_samples(d, n, 1);
        for _ in 0..repeat {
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
