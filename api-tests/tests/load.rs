//! Load on the real binary: 50 concurrent clients ask and tell on learners and read a session
//! (its summary, trials and merit) for 30 s. Every answer must be a success, and every
//! acknowledged tell must be in its learner afterwards, also after a SIGKILL and a restart.
//! The latency percentiles and the requests per second held are printed for the closing note,
//! not asserted (the machine is shared); the bound asserted is a generous one on the worst case.

use api_tests::Server;
use serde_json::{Value, json};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

const CLIENTS: usize = 50;
const LEARNERS: usize = 5;
/// How long the load lasts (`GRASPLAB_LOAD_SECONDS` overrides it, e.g. for a quick look).
const SECONDS: u64 = 30;
/// The worst latency tolerated: a request that takes longer is stuck, not slow.
const STUCK: Duration = Duration::from_secs(20);

/// A smooth 2-D reward with its peak at (0.3, 0.7).
fn reward(x: &[f64]) -> f64 {
    let q = ((x[0] - 0.3) / 0.2).powi(2) + ((x[1] - 0.7) / 0.2).powi(2);
    (0.9 * (-0.5 * q).exp()).clamp(0.0, 1.0)
}

/// What the clients saw.
#[derive(Default)]
struct Tally {
    /// Latency of every request, s, by kind.
    ask: Vec<f64>,
    tell: Vec<f64>,
    read: Vec<f64>,
    /// Every acknowledged tell: learner index, x, reward.
    told: Vec<(usize, Vec<f64>, f64)>,
    /// Every answer that was not a success.
    errors: Vec<String>,
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() as f64 - 1.0) * p).round() as usize]
}

fn timed(t: &mut Vec<f64>, f: impl FnOnce() -> (u16, Value)) -> (u16, Value) {
    let t0 = Instant::now();
    let answer = f();
    t.push(t0.elapsed().as_secs_f64());
    answer
}

/// Every observation of learner `id` as (x, reward).
fn observations(s: &Server, id: &str) -> Vec<(Vec<f64>, f64)> {
    let (status, v) = s.get(&format!("/api/learners/{id}"));
    assert_eq!(status, 200, "{v}");
    v["observations"]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| {
            let x = o["x"]
                .as_array()
                .unwrap()
                .iter()
                .map(|c| c.as_f64().unwrap())
                .collect();
            (x, o["reward"].as_f64().unwrap())
        })
        .collect()
}

/// Asserts that every acknowledged tell is among the learners' observations, and no more.
fn all_told_are_kept(s: &Server, learners: &[String], told: &[(usize, Vec<f64>, f64)], when: &str) {
    for (k, id) in learners.iter().enumerate() {
        let mut kept = observations(s, id);
        let mine: Vec<_> = told.iter().filter(|t| t.0 == k).collect();
        assert_eq!(
            kept.len(),
            mine.len(),
            "{when}: learner {k} holds another count"
        );
        for (_, x, r) in mine {
            let at = kept
                .iter()
                .position(|(kx, kr)| kx == x && kr == r)
                .unwrap_or_else(|| panic!("{when}: learner {k} lost the tell {x:?} → {r}"));
            kept.swap_remove(at);
        }
    }
}

#[test]
fn fifty_clients_ask_tell_and_read_for_30_s_without_errors_or_lost_observations() {
    let seconds = std::env::var("GRASPLAB_LOAD_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(SECONDS);
    let data = tempfile::tempdir().unwrap();
    let s = Server::start(data.path());
    let learners: Vec<String> = (0..LEARNERS)
        .map(|_| {
            let (status, v) = s.post(
                "/api/learners",
                &json!({"bounds": [[0.0, 1.0], [0.0, 1.0]], "kernel_widths": [0.15, 0.15]}),
            );
            assert_eq!(status, 201, "{v}");
            v["id"].as_str().unwrap().to_owned()
        })
        .collect();
    let (status, session) = s.post("/api/sessions", &json!({"scene": "wooden-box", "seed": 5}));
    assert_eq!(status, 201, "{session}");
    let session = session["id"].as_str().unwrap().to_owned();
    for _ in 0..2 {
        let (status, t) = s.post(&format!("/api/sessions/{session}/trials"), &json!({}));
        assert_eq!(status, 201, "{t}");
    }

    let tally = Mutex::new(Tally::default());
    let stop = AtomicBool::new(false);
    let started = Instant::now();
    std::thread::scope(|scope| {
        for client in 0..CLIENTS {
            let (s, tally, stop, learners, session) = (&s, &tally, &stop, &learners, &session);
            scope.spawn(move || {
                let mut mine = Tally::default();
                let k = client % LEARNERS;
                let mut round = 0usize;
                while !stop.load(Ordering::Relaxed) {
                    if client % 2 == 0 {
                        let id = &learners[k];
                        let (status, a) = timed(&mut mine.ask, || {
                            s.post(&format!("/api/learners/{id}/ask"), &json!({}))
                        });
                        if status != 200 {
                            mine.errors.push(format!("ask {status}: {a}"));
                            continue;
                        }
                        let x: Vec<f64> = a["x"]
                            .as_array()
                            .unwrap()
                            .iter()
                            .map(|c| c.as_f64().unwrap())
                            .collect();
                        let r = reward(&x);
                        let (status, t) = timed(&mut mine.tell, || {
                            s.post(
                                &format!("/api/learners/{id}/tell"),
                                &json!({"x": x, "reward": r}),
                            )
                        });
                        if status == 200 {
                            mine.told.push((k, x, r));
                        } else {
                            mine.errors.push(format!("tell {status}: {t}"));
                        }
                    } else {
                        let path = match round % 3 {
                            0 => "/api/sessions".to_owned(),
                            1 => format!("/api/sessions/{session}/trials?limit=50"),
                            _ => format!("/api/sessions/{session}/merit?dims=0,5&resolution=16"),
                        };
                        let (status, v) = timed(&mut mine.read, || s.get(&path));
                        if status != 200 {
                            mine.errors.push(format!("GET {path} {status}: {v}"));
                        }
                    }
                    round += 1;
                }
                let mut all = tally.lock().unwrap();
                all.ask.extend(mine.ask);
                all.tell.extend(mine.tell);
                all.read.extend(mine.read);
                all.told.extend(mine.told);
                all.errors.extend(mine.errors);
            });
        }
        std::thread::sleep(Duration::from_secs(seconds));
        stop.store(true, Ordering::Relaxed);
    });
    let elapsed = started.elapsed().as_secs_f64();
    let mut t = tally.into_inner().unwrap();
    assert!(
        t.errors.is_empty(),
        "{} errors, e.g. {:?}",
        t.errors.len(),
        &t.errors[..t.errors.len().min(5)]
    );
    let mut all: Vec<f64> = t
        .ask
        .iter()
        .chain(&t.tell)
        .chain(&t.read)
        .copied()
        .collect();
    for v in [&mut t.ask, &mut t.tell, &mut t.read, &mut all] {
        v.sort_by(f64::total_cmp);
    }
    let ms = |v: &[f64], p| percentile(v, p) * 1e3;
    eprintln!(
        "load: {CLIENTS} clients for {elapsed:.1} s: {} requests, {:.0} requests/s held; \
         {} tells acknowledged",
        all.len(),
        all.len() as f64 / elapsed,
        t.told.len()
    );
    for (name, v) in [
        ("ask", &t.ask),
        ("tell", &t.tell),
        ("read", &t.read),
        ("all", &all),
    ] {
        eprintln!(
            "load: {name:5} n = {:6}  p50 {:7.1} ms  p99 {:7.1} ms  max {:7.1} ms",
            v.len(),
            ms(v, 0.5),
            ms(v, 0.99),
            ms(v, 1.0)
        );
    }
    assert!(
        !t.told.is_empty() && !t.read.is_empty(),
        "the clients got nothing done"
    );
    let worst = all.last().copied().unwrap_or(0.0);
    assert!(
        worst < STUCK.as_secs_f64(),
        "a request took {worst:.1} s: the server stalled"
    );

    all_told_are_kept(&s, &learners, &t.told, "under load");
    s.kill();
    let s = Server::start(data.path());
    all_told_are_kept(&s, &learners, &t.told, "after SIGKILL and restart");
}
