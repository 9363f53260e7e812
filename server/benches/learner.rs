//! Criterion benchmark of the learner: ask for d = 1 and 6 and N = 50 … 1000 samples, tell up to
//! N = 2000, and the merit landscape on a 64 × 64 slice.
//!
//! The samples imitate a learning run: 30 % spread uniformly over the box, 70 % clustered
//! around two good regions (std 0.05 of the range), rewards from a smooth two-peaked function
//! plus noise; default kernel widths (15 % of the range) and default search settings.
// criterion_group! generates an undocumented public function.
#![allow(missing_docs)]

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use grasplab::learner::{Bounds, Learner, LearnerParams, landscape};
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};

/// A learner of dimension `d` holding `n` samples of a learning-run-like data set.
pub fn learner_with_samples(d: usize, n: usize, seed: u64) -> Learner {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let bounds = Bounds::new(vec![[0.0, 1.0]; d]).unwrap();
    let mut learner = Learner::new(bounds.clone(), LearnerParams::for_bounds(&bounds)).unwrap();
    let peaks = [vec![0.3; d], vec![0.7; d]];
    let spread = Normal::new(0.0, 0.05).unwrap();
    let reward = |x: &[f64]| -> f64 {
        peaks
            .iter()
            .zip([0.9, 0.7])
            .map(|(p, h)| {
                let q: f64 = x.iter().zip(p).map(|(a, b)| ((a - b) / 0.2).powi(2)).sum();
                h * (-0.5 * q).exp()
            })
            .fold(0.0, f64::max)
    };
    for i in 0..n {
        let x: Vec<f64> = if i % 10 < 3 {
            (0..d).map(|_| rng.random::<f64>()).collect()
        } else {
            let p = &peaks[i % 2];
            p.iter()
                .map(|c| (c + spread.sample(&mut rng)).clamp(0.0, 1.0))
                .collect()
        };
        let r = (reward(&x) + rng.random_range(-0.05..0.05)).clamp(0.0, 1.0);
        learner.tell(&x, r).unwrap();
    }
    learner
}

fn ask(c: &mut Criterion) {
    let mut group = c.benchmark_group("ask");
    group.sample_size(10);
    for d in [1usize, 6] {
        for n in [50usize, 100, 500, 1000] {
            let learner = learner_with_samples(d, n, 1);
            group.bench_with_input(BenchmarkId::new(format!("d{d}"), n), &learner, |b, l| {
                b.iter(|| l.ask())
            });
        }
    }
    group.finish();
}

fn tell(c: &mut Criterion) {
    let mut group = c.benchmark_group("tell");
    group.sample_size(10);
    for n in [100usize, 1000, 2000] {
        let learner = learner_with_samples(6, n, 2);
        group.bench_with_input(BenchmarkId::new("d6", n), &learner, |b, l| {
            b.iter_batched(
                || l.clone(),
                // The learner is returned so that criterion drops it outside the timing: freeing
                // the clone's matrices is not part of a tell.
                |mut l| {
                    l.tell(&[0.5; 6], 0.5).unwrap();
                    l
                },
                criterion::BatchSize::LargeInput,
            )
        });
    }
    group.finish();
}

fn merit_landscape(c: &mut Criterion) {
    let mut group = c.benchmark_group("landscape");
    group.sample_size(10);
    let learner = learner_with_samples(6, 100, 1);
    group.bench_function("d6/100/64x64", |b| {
        b.iter(|| landscape(&learner, &[0, 1], 64, &[0.5; 6]).unwrap())
    });
    group.finish();
}

criterion_group!(benches, ask, tell, merit_landscape);
criterion_main!(benches);
