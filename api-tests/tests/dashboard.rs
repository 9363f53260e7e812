//! The dashboard in a real headless chromium against the real `grasplab` binary (issue 12): a
//! user creates a session from the form with a demonstration motion of their own, runs trials and
//! watches the charts (with the scene's oracle), the heatmap and the trial table grow, turns the
//! heatmap to other dimensions, opens a trial, uploads a good and a broken grasps file, runs and
//! stops a background run, stops another with the emergency stop, and sees the page recover by
//! itself from a `kill -9` of the server.
//!
//! Elements are found by the `data-testid` contract in notes/common3.md. Every step saves a
//! screenshot under `<target dir>/test-artifacts/dashboard/` (or `$GRASPLAB_TEST_ARTIFACTS`);
//! with `GRASPLAB_UPDATE_SCREENSHOT=1` the session view after three trials is also copied to
//! `web/docs/session-view.png`, the picture the README opens with.

use std::path::Path;
use std::time::Duration;

use api_tests::browser::{Browser, WAIT};
use api_tests::{Driver, Server};
use serde_json::{Value, json};

/// The box scene runs a trial in a few seconds.
const SCENE: &str = "wooden-box";

const CONNECTION: &str = "[data-testid=connection]";
const SESSION_VIEW: &str = "[data-testid=session-view]";
const RUN_ONE: &str = "button[data-testid=run-one]";
const RUN_N: &str = "button[data-testid=run-n]";
const RUN_COUNT: &str = "input[data-testid=run-count]";
const STOP_RUN: &str = "button[data-testid=stop-run]";
const PROGRESS: &str = "progress[data-testid=run-progress]";
const REWARD_CHART: &str = "[data-testid=reward-chart]";
const EXPLOITATION_CHART: &str = "[data-testid=exploitation-chart]";
const HEATMAP: &str = "[data-testid=merit-heatmap]";
const TRIAL_ROW: &str = "tr[data-testid=trial-row]";
const TRIAL_DETAIL: &str = "[data-testid=trial-detail]";
const GRASPS_FILE: &str = "input[type=file][data-testid=grasps-file]";
const GRASPS_MESSAGE: &str = "[data-testid=grasps-message]";
const ESTOP: &str = "button[data-testid=estop]";
const REWARD_PROMPT: &str = "[data-testid=reward-prompt]";
const REWARD_INPUT: &str = "input[data-testid=reward-input]";
const REWARD_SUBMIT: &str = "button[data-testid=reward-submit]";

/// The session's committed trials, from the REST API.
fn rest_trials(s: &Server, id: &str) -> Vec<Value> {
    let (status, v) = s.get(&format!("/api/sessions/{id}/trials?limit=1000"));
    assert_eq!(status, 200, "{v}");
    v["trials"].as_array().expect("trials").clone()
}

/// The number of observations of the session's learner (prior data and trials), from REST.
fn observation_count(s: &Server, learner: &str) -> u64 {
    let (status, l) = s.get(&format!("/api/learners/{learner}"));
    assert_eq!(status, 200, "{l}");
    l["observation_count"].as_u64().expect("observation_count")
}

/// Trial numbers the table shows, sorted.
fn table_trials(b: &Browser) -> Vec<u64> {
    let mut n: Vec<u64> = b
        .attrs(TRIAL_ROW, "data-trial")
        .into_iter()
        .map(|v| {
            v.and_then(|v| v.parse().ok())
                .expect("a trial row with a numeric data-trial")
        })
        .collect();
    n.sort_unstable();
    n
}

/// Waits until a user could press `css` (present, shown and enabled).
fn wait_enabled(b: &Browser, css: &str) {
    b.wait_until(&format!("`{css}` enabled"), WAIT, |b| {
        if b.is_displayed(css) && b.is_enabled(css) {
            Ok(())
        } else {
            Err(format!(
                "shown {}, enabled {}",
                b.is_displayed(css),
                b.is_enabled(css)
            ))
        }
    });
}

/// Waits until the page shows exactly `n` trials: rows, chart points and the heatmap's trials.
fn wait_trials_shown(b: &Browser, n: u64) {
    b.wait_count(TRIAL_ROW, n as usize);
    let want = format!("= {n}");
    b.wait_number(REWARD_CHART, "data-points", &want, |k| k == n);
    b.wait_number(EXPLOITATION_CHART, "data-points", &want, |k| k == n);
    b.wait_number(HEATMAP, "data-trials", &want, |k| k == n);
}

/// Waits until run `run` of session `id` is no longer running (`what` names the wait) and
/// returns it.
fn wait_run_ended(b: &Browser, s: &Server, id: &str, run: &str, what: &str) -> Value {
    b.wait_until(what, WAIT, |_| {
        let (_, r) = s.get(&format!("/api/sessions/{id}/runs/{run}"));
        if r["state"] == "running" {
            Err(r.to_string())
        } else {
            Ok(r)
        }
    })
}

/// Waits until the run's progress bar is hidden (`what` names the wait).
fn wait_progress_gone(b: &Browser, what: &str) {
    b.wait_until(what, WAIT, |b| {
        if b.is_displayed(PROGRESS) {
            Err("still shown".into())
        } else {
            Ok(())
        }
    });
}

#[test]
fn a_user_creates_a_session_runs_and_inspects_trials_uploads_grasps_and_stops_a_run() {
    let s = Server::start_temp();
    let b = Browser::start("dashboard");
    let files = tempfile::tempdir().unwrap();

    // The sessions page of an empty lab, and the new-session form with the scene's preview.
    b.goto(&format!("{}/#/sessions", s.url));
    b.wait_for("[data-testid=sessions-table]");
    b.wait_for(CONNECTION);
    assert_eq!(b.count("tr[data-testid=session-row]"), 0);
    b.wait_for("[data-testid=new-session]");
    b.wait_for(&format!(
        "select[data-testid=new-session-scene] option[value='{SCENE}']"
    ));
    b.select("select[data-testid=new-session-scene]", SCENE);
    b.wait_displayed("[data-testid=scene-preview]");
    b.fill("input[data-testid=new-session-seed]", "1");
    b.set_checked(
        "input[type=checkbox][data-testid=new-session-use-demos]",
        true,
    );
    // The simulated arm held to the real PA-10's speeds, as a lab rehearsing its arm would ask.
    b.set_checked(
        "input[type=checkbox][data-testid=new-session-real-limits]",
        true,
    );
    // The session reaches with a demonstration motion uploaded from the form.
    let motion =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/demonstrations/reach-to-grasp.csv");
    b.choose_file("input[type=file][data-testid=new-session-motion]", &motion);
    b.scroll_to("[data-testid=new-session]");
    b.screenshot("01-new-session-form");
    b.click("button[data-testid=new-session-submit]");

    // On 201 the page shows the new session, which the API confirms.
    let id = b.wait_attr(SESSION_VIEW, "data-session-id", "set", |v| !v.is_empty());
    assert!(
        b.current_url().ends_with(&format!("#/sessions/{id}")),
        "{}",
        b.current_url()
    );
    let (status, session) = s.get(&format!("/api/sessions/{id}"));
    assert_eq!(status, 200, "the form created session {id}: {session}");
    assert_eq!(
        (
            &session["scene"],
            &session["seed"],
            &session["use_demonstrations"],
            &session["trials"]
        ),
        (&json!(SCENE), &json!(1), &json!(true), &json!(0)),
        "{session}"
    );
    assert_eq!(session["limits"], "real", "{session}");
    b.wait_until("the session's facts to name its arm limits", WAIT, |b| {
        let facts = b.text("p.facts").unwrap_or_default();
        if facts.contains("arm limits the real PA-10's") {
            Ok(())
        } else {
            Err(facts)
        }
    });
    let learner = session["learner_id"].as_str().unwrap().to_owned();
    let (_, demos) = s.get("/api/demonstrations");
    let demos = demos.as_array().expect("a list").clone();
    assert_eq!(demos.len(), 1, "the form uploaded the motion: {demos:?}");
    assert_eq!(session["demonstration"], demos[0]["id"], "{session}");
    // The box's landscape report ships with the server: its oracle is drawn on the reward chart.
    let oracle = session["oracle"]["mean"]
        .as_f64()
        .unwrap_or_else(|| panic!("the shipped scene has an oracle: {session}"));
    b.wait_attr(REWARD_CHART, "data-oracle", "the session's oracle", |v| {
        v.parse::<f64>().is_ok_and(|v| (v - oracle).abs() < 1e-9)
    });
    b.wait_attr_eq(CONNECTION, "data-state", "live");
    wait_trials_shown(&b, 0);
    b.wait_for("iframe[data-testid=viewer]");
    b.screenshot("02-session-created");

    // Three trials, one click each: the table, both charts and the heatmap follow each one.
    for n in 1..=3 {
        wait_enabled(&b, RUN_ONE);
        b.click(RUN_ONE);
        b.wait_for(&format!("{TRIAL_ROW}[data-trial='{n}']"));
        wait_trials_shown(&b, n);
        b.scroll_to(REWARD_CHART);
        b.screenshot(&format!("03-trial-{n}"));
    }
    let trials = rest_trials(&s, &id);
    let numbers: Vec<u64> = trials.iter().map(|t| t["n"].as_u64().unwrap()).collect();
    assert_eq!(numbers, [1, 2, 3]);
    assert_eq!(table_trials(&b), numbers);
    // The heatmap turns to another pair of grasp parameters.
    b.wait_attr_eq(HEATMAP, "data-dims", "0,1");
    b.select("select[data-testid=merit-dim-x]", "2");
    b.wait_attr_eq(HEATMAP, "data-dims", "2,1");
    b.select("select[data-testid=merit-dim-x]", "0");
    b.wait_attr_eq(HEATMAP, "data-dims", "0,1");
    let view = b.screenshot_page("session-view");
    if std::env::var("GRASPLAB_UPDATE_SCREENSHOT").is_ok_and(|v| v == "1") {
        let docs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../web/docs");
        std::fs::create_dir_all(&docs).unwrap();
        std::fs::copy(&view, docs.join("session-view.png")).unwrap();
    }

    // A click on a row opens that trial.
    b.click(&format!("{TRIAL_ROW}[data-trial='2']"));
    b.wait_attr_eq(TRIAL_DETAIL, "data-trial", "2");
    let detail = b.text(TRIAL_DETAIL).unwrap_or_default().to_lowercase();
    for shown in ["reward", "contact", "reverse"] {
        assert!(
            detail.contains(shown),
            "the detail panel names the {shown}: {detail:?}"
        );
    }
    b.scroll_to(TRIAL_DETAIL);
    b.screenshot("04-trial-detail");

    // A good grasps file (the scene's CSV format) is accepted and joins the learner's data.
    let before = observation_count(&s, &learner);
    let good = files.path().join("more-grasps.csv");
    std::fs::write(
        &good,
        "x,y,z,rx,ry,rz,reward\n0.01,0.0,0.12,0.0,0.0,0.2,0.3\n",
    )
    .unwrap();
    b.choose_file(GRASPS_FILE, &good);
    b.wait_attr_eq(GRASPS_MESSAGE, "data-status", "accepted");
    assert_eq!(observation_count(&s, &learner), before + 1);
    b.scroll_to(GRASPS_MESSAGE);
    b.screenshot("05-grasps-accepted");

    // A broken one (a reward outside [0, 1]) is refused with the server's own message, and
    // nothing changes. The same bytes sent to the API give the message to expect.
    let broken_csv = "x,y,z,rx,ry,rz,reward\n0.01,0.0,0.12,0.0,0.0,0.2,1.7\n";
    let (status, refusal) = s.post_bytes(
        &format!("/api/sessions/{id}/grasps"),
        "text/csv",
        broken_csv.as_bytes(),
    );
    assert_eq!(status, 422, "{refusal}");
    let message = refusal["message"].as_str().unwrap().to_owned();
    let broken = files.path().join("broken-grasps.csv");
    std::fs::write(&broken, broken_csv).unwrap();
    b.choose_file(GRASPS_FILE, &broken);
    b.wait_attr_eq(GRASPS_MESSAGE, "data-status", "rejected");
    b.wait_until("the server's message beside the drop zone", WAIT, |b| {
        let shown = b.text(GRASPS_MESSAGE).unwrap_or_default();
        if shown.contains(&message) {
            Ok(())
        } else {
            Err(format!("{shown:?}, want {message:?}"))
        }
    });
    assert_eq!(
        observation_count(&s, &learner),
        before + 1,
        "nothing changed"
    );
    assert_eq!(rest_trials(&s, &id).len(), 3);
    assert_eq!(b.count(TRIAL_ROW), 3);
    b.scroll_to(GRASPS_MESSAGE);
    b.screenshot("06-grasps-rejected");

    // A background run of 500 (far more than the test waits for, so that the stop lands mid-run even
    // on a loaded machine), shown as a progress bar, stopped after its first trials.
    b.fill(RUN_COUNT, "500");
    b.click(RUN_N);
    b.wait_displayed(PROGRESS);
    b.wait_attr_eq(PROGRESS, "max", "500");
    b.wait_number(PROGRESS, "value", ">= 1", |v| v >= 1);
    let (_, session) = s.get(&format!("/api/sessions/{id}"));
    let run = session["active_run"]
        .as_str()
        .unwrap_or_else(|| panic!("the button started a run: {session}"))
        .to_owned();
    b.scroll_to(PROGRESS);
    b.screenshot("07-run-running");
    wait_enabled(&b, STOP_RUN);
    b.click(STOP_RUN);
    let stopped = wait_run_ended(&b, &s, &id, &run, "the run to stop");
    assert_eq!(stopped["state"], "stopped", "{stopped}");
    let done = stopped["completed"].as_u64().unwrap();
    assert!((1..500).contains(&done), "{stopped}");
    wait_progress_gone(&b, "the progress bar to go");
    let total = rest_trials(&s, &id).len() as u64;
    assert_eq!(total, 3 + done);
    wait_trials_shown(&b, total);
    b.scroll_to(REWARD_CHART);
    b.screenshot("08-run-stopped");

    // Another run, stopped by the emergency stop, which stops every run.
    wait_enabled(&b, RUN_N);
    b.click(RUN_N);
    b.wait_displayed(PROGRESS);
    let run = b.wait_until("the second run to start", WAIT, |_| {
        let (_, session) = s.get(&format!("/api/sessions/{id}"));
        session["active_run"]
            .as_str()
            .map(str::to_owned)
            .ok_or_else(|| session.to_string())
    });
    wait_enabled(&b, ESTOP);
    b.click(ESTOP);
    let stopped = wait_run_ended(&b, &s, &id, &run, "the emergency stop to stop the run");
    assert_eq!(stopped["state"], "stopped", "{stopped}");
    assert!(stopped["completed"].as_u64().unwrap() < 500, "{stopped}");
    wait_progress_gone(&b, "the progress bar to go after the emergency stop");
    let total = rest_trials(&s, &id).len() as u64;
    wait_trials_shown(&b, total);

    // In a narrow window (a phone, a side-by-side window) the session view still fits its
    // width: the panels stack instead of sticking out.
    b.resize(420, 900);
    assert!(
        b.horizontal_overflow() <= 1,
        "the session view is {} px wider than a 420 px window",
        b.horizontal_overflow()
    );
    b.scroll_to(REWARD_CHART);
    b.screenshot("08b-narrow-window");
    b.resize(api_tests::browser::WINDOW.0, api_tests::browser::WINDOW.1);

    // The sessions list shows the session with its trials.
    b.goto(&format!("{}/#/sessions", s.url));
    let row = format!("tr[data-testid=session-row][data-session-id='{id}']");
    b.wait_for(&row);
    b.wait_until("the session's row to show its scene", WAIT, |b| {
        let text = b.text(&row).unwrap_or_default();
        if text.contains(SCENE) {
            Ok(())
        } else {
            Err(format!("{text:?}"))
        }
    });
    b.screenshot("09-sessions-list");
}

#[test]
fn after_a_kill_9_and_restart_of_the_server_the_page_reconnects_and_shows_the_truth() {
    let data = tempfile::tempdir().unwrap();
    let s = Server::start(data.path());
    let addr = s.addr().to_owned();
    let url = s.url.clone();
    let (status, session) = s.post("/api/sessions", &json!({"scene": SCENE, "seed": 1}));
    assert_eq!(status, 201, "{session}");
    let id = session["id"].as_str().unwrap().to_owned();
    let (status, trial) = s.post(&format!("/api/sessions/{id}/trials"), &json!({}));
    assert_eq!(status, 201, "{trial}");

    let b = Browser::start("dashboard-restart");
    b.goto(&format!("{url}/#/sessions/{id}"));
    b.wait_attr_eq(SESSION_VIEW, "data-session-id", &id);
    b.wait_attr_eq(CONNECTION, "data-state", "live");
    wait_trials_shown(&b, 1);

    // A run from the page, killed with SIGKILL after it has streamed a trial.
    b.fill(RUN_COUNT, "40");
    b.click(RUN_N);
    b.wait_displayed(PROGRESS);
    b.wait_until("a trial of the run in the table", WAIT, |b| {
        match b.count(TRIAL_ROW) {
            n if n >= 2 => Ok(()),
            n => Err(format!("{n} rows")),
        }
    });
    b.scroll_to(CONNECTION);
    b.screenshot("10-run-before-kill");
    s.kill();
    b.wait_attr_eq(CONNECTION, "data-state", "reconnecting");
    b.scroll_to(CONNECTION);
    b.screenshot("11-server-down");

    // The same data directory and port again: the page comes back by itself.
    let s = Server::start_at(data.path(), &addr);
    b.wait_attr_for(
        CONNECTION,
        "data-state",
        "= \"live\"",
        Duration::from_secs(60),
        |v| v == "live",
    );
    let (_, session) = s.get(&format!("/api/sessions/{id}"));
    assert_eq!(session["active_run"], Value::Null, "{session}");
    let runs = session["runs"].as_array().unwrap();
    assert_eq!(runs.last().unwrap()["state"], "interrupted", "{session}");
    let kept = rest_trials(&s, &id).len() as u64;
    assert!(kept >= 2, "{kept}");
    wait_trials_shown(&b, kept);
    wait_progress_gone(&b, "the interrupted run's progress bar to go");
    assert_eq!(
        table_trials(&b),
        (1..=kept).collect::<Vec<_>>(),
        "the table shows the committed trials"
    );
    b.scroll_to(CONNECTION);
    b.screenshot("12-server-back");

    // Live again: a trial run now appears without a reload.
    wait_enabled(&b, RUN_ONE);
    b.click(RUN_ONE);
    wait_trials_shown(&b, kept + 1);
    b.scroll_to(CONNECTION);
    b.screenshot("13-live-after-restart");

    // A trial a robot fault ended (here: a remote session whose driver is not running) shows
    // as failed with its reason, not as a reward of 0.
    let (status, remote) = s.post(
        "/api/sessions",
        &json!({"scene": SCENE, "backend": "remote", "driver": "ws://127.0.0.1:9"}),
    );
    assert_eq!(status, 201, "{remote}");
    let remote = remote["id"].as_str().unwrap().to_owned();
    b.goto(&format!("{url}/#/sessions/{remote}"));
    b.wait_attr_eq(SESSION_VIEW, "data-session-id", &remote);
    wait_enabled(&b, RUN_ONE);
    b.click(RUN_ONE);
    let failed = "td[data-testid=trial-failed]";
    b.wait_for(failed);
    let reason = b.attr(failed, "title").unwrap_or_default();
    assert!(reason.contains("cannot reach"), "{reason:?}");
    let (_, trials) = s.get(&format!("/api/sessions/{remote}/trials"));
    assert_eq!(
        trials["trials"][0]["failure"].as_str(),
        Some(reason.as_str())
    );
    b.click(TRIAL_ROW);
    b.wait_until("the detail to say the trial failed", WAIT, |b| {
        let text = b.text(TRIAL_DETAIL).unwrap_or_default();
        if text.contains("the trial failed") {
            Ok(())
        } else {
            Err(format!("{text:?}"))
        }
    });
    b.screenshot("14-failed-trial");
}

/// Waits until the operator's prompt asks for trial `n`'s reward and returns its text.
fn wait_prompt_for(b: &Browser, n: u64) -> String {
    b.wait_attr_eq(REWARD_PROMPT, "data-trial", &n.to_string());
    b.wait_displayed(REWARD_PROMPT);
    b.wait_until("the prompt to show what the driver measured", WAIT, |b| {
        let text = b.text(REWARD_PROMPT).unwrap_or_default();
        if text.contains(&format!("Trial {n} awaits your reward")) && text.contains("rose") {
            Ok(text)
        } else {
            Err(format!("{text:?}"))
        }
    })
}

/// Types `reward` into the prompt and submits it.
fn enter_reward(b: &Browser, reward: &str) {
    wait_enabled(b, REWARD_SUBMIT);
    b.fill(REWARD_INPUT, reward);
    b.click(REWARD_SUBMIT);
}

#[test]
fn an_operator_enters_the_reward_the_driver_did_not_measure_and_sees_the_trial_complete() {
    let driver = Driver::start_with(SCENE, "127.0.0.1:0", &["--operator-reward"]);
    let s = Server::start_temp();
    let (status, session) = s.post(
        "/api/sessions",
        &json!({"scene": SCENE, "seed": 2, "backend": "remote", "driver": driver.url}),
    );
    assert_eq!(status, 201, "{session}");
    let id = session["id"].as_str().unwrap().to_owned();
    let learner = session["learner_id"].as_str().unwrap().to_owned();
    let prior = observation_count(&s, &learner);

    let b = Browser::start("dashboard-operator");
    b.goto(&format!("{}/#/sessions/{id}", s.url));
    b.wait_attr_eq(SESSION_VIEW, "data-session-id", &id);
    b.wait_attr_eq(CONNECTION, "data-state", "live");
    assert!(
        !b.is_displayed(REWARD_PROMPT),
        "no trial awaits a reward yet"
    );

    // One trial: the driver withholds its reward, so the page asks the operator.
    wait_enabled(&b, RUN_ONE);
    b.click(RUN_ONE);
    let prompt = wait_prompt_for(&b, 1);
    println!("prompt: {prompt}");
    b.wait_for(&format!(
        "{TRIAL_ROW}[data-trial='1'] td[data-testid=trial-awaiting]"
    ));
    b.wait_until("no trial to start while one awaits", WAIT, |b| {
        if b.is_enabled(RUN_ONE) {
            Err("Run one trial is enabled".into())
        } else {
            Ok(())
        }
    });
    b.scroll_to(REWARD_PROMPT);
    b.screenshot("20-reward-prompt");
    assert_eq!(observation_count(&s, &learner), prior);

    // An out-of-range reward is refused on the page; a good one completes the trial.
    enter_reward(&b, "1.5");
    b.wait_until("the page to refuse 1.5", WAIT, |b| {
        let text = b.text("[data-testid=session-notice]").unwrap_or_default();
        if text.contains("0 to 1") {
            Ok(())
        } else {
            Err(format!("{text:?}"))
        }
    });
    assert_eq!(observation_count(&s, &learner), prior);
    enter_reward(&b, "0.7");
    b.wait_until("the prompt to go", WAIT, |b| {
        if b.is_displayed(REWARD_PROMPT) {
            Err("still shown".into())
        } else {
            Ok(())
        }
    });
    let cell = format!("{TRIAL_ROW}[data-trial='1'] td[data-testid=trial-reward]");
    b.wait_for(&cell);
    assert_eq!(b.text(&cell).as_deref(), Some("0.700"));
    let trials = rest_trials(&s, &id);
    assert_eq!(
        (
            trials[0]["reward"].as_f64(),
            trials[0]["awaiting_reward"].as_bool()
        ),
        (Some(0.7), Some(false)),
        "{trials:?}"
    );
    assert_eq!(observation_count(&s, &learner), prior + 1);
    wait_trials_shown(&b, 1);
    b.screenshot("21-reward-entered");

    // A run of two waits for each reward, says so in its progress, and finishes.
    wait_enabled(&b, RUN_N);
    b.fill(RUN_COUNT, "2");
    b.click(RUN_N);
    wait_prompt_for(&b, 2);
    b.wait_until("the progress to say it waits", WAIT, |b| {
        let text = b.text(".progress-text").unwrap_or_default();
        if text.contains("waiting for the reward of trial 2") {
            Ok(())
        } else {
            Err(format!("{text:?}"))
        }
    });
    b.scroll_to(REWARD_PROMPT);
    b.screenshot("22-run-waits");
    enter_reward(&b, "0.2");
    wait_prompt_for(&b, 3);
    enter_reward(&b, "1");
    let (_, view) = s.get(&format!("/api/sessions/{id}"));
    let run = view["runs"][0]["id"].as_str().unwrap().to_owned();
    let ended = wait_run_ended(&b, &s, &id, &run, "the run to finish");
    assert_eq!(ended["state"], "finished", "{ended}");
    wait_trials_shown(&b, 3);
    wait_progress_gone(&b, "the finished run's progress bar to go");
    let rewards: Vec<f64> = rest_trials(&s, &id)
        .iter()
        .map(|t| t["reward"].as_f64().unwrap())
        .collect();
    assert_eq!(rewards, [0.7, 0.2, 1.0]);
    assert_eq!(observation_count(&s, &learner), prior + 3);
    b.screenshot("23-run-finished");
}
