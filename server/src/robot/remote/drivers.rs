//! Every driver connection the server holds, so that an emergency stop reaches them all.

use std::sync::{Arc, Mutex, Weak};
use std::time::{Duration, Instant};

use super::link::Link;

/// What an emergency stop did at one driver.
#[derive(Debug, Clone, PartialEq)]
pub struct StopReport {
    /// The driver's URL.
    pub url: String,
    /// Time from the stop's start to the driver's `stopped` arriving, s; none when it did not
    /// answer within the wait.
    pub acknowledged_after: Option<f64>,
}

/// The live links, held weakly: a link belongs to its robot and leaves with it.
#[derive(Default)]
pub struct Drivers {
    links: Mutex<Vec<Weak<Link>>>,
}

impl Drivers {
    /// Remembers `link` for emergency stops.
    pub fn register(&self, link: &Arc<Link>) {
        let mut links = self.links.lock().unwrap_or_else(|e| e.into_inner());
        links.retain(|l| l.upgrade().is_some_and(|l| l.is_alive()));
        links.push(Arc::downgrade(link));
    }

    /// Sends `stop` to every connected driver at once, then waits up to `wait` for their
    /// `stopped` answers.
    pub fn stop_all(&self, reason: &str, wait: Duration) -> Vec<StopReport> {
        let started = Instant::now();
        let links: Vec<Arc<Link>> = {
            let links = self.links.lock().unwrap_or_else(|e| e.into_inner());
            links
                .iter()
                .filter_map(Weak::upgrade)
                .filter(|l| l.is_alive())
                .collect()
        };
        // Every stop leaves before any answer is awaited.
        let pending: Vec<_> = links.iter().map(|l| (l.url(), l.stop(reason))).collect();
        let deadline = started + wait;
        pending
            .into_iter()
            .map(|(url, rx)| StopReport {
                url: url.to_owned(),
                acknowledged_after: rx.and_then(|rx| {
                    let left = deadline.saturating_duration_since(Instant::now());
                    rx.recv_timeout(left)
                        .ok()
                        .map(|at| at.duration_since(started).as_secs_f64())
                }),
            })
            .collect()
    }
}
