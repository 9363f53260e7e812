// #/sessions/ID: run one trial, run N, stop, the emergency stop; the operator's reward for a
// trial the robot measured none of; the live charts, the merit heatmap, the trial table with a
// trial's detail, the Rerun viewer and the grasps upload.
import { api, allTrials, errorText } from "../api/client";
import { GRASP_DIMS, type SessionEvent, type SessionOut, type TrialDetailOut, type TrialOut } from "../api/types";
import { field, fill, fmt, h } from "../dom";
import { ExploitationChart, RewardChart } from "../components/charts";
import { Heatmap, type Point, type Quantity } from "../components/heatmap";
import { dropZone } from "../components/dropzone";
import type { Page } from "../router";

const HEATMAP_RESOLUTION = 48;

export function sessionPage(root: HTMLElement, id: string): Page {
  let session: SessionOut | null = null;
  let trials: TrialOut[] = [];
  let selected: number | null = null;

  const title = h("h1", {}, `Session ${id.slice(0, 8)}`);
  const facts = h("p", { class: "facts" });
  const notice = h("p", { class: "notice", role: "alert", "data-testid": "session-notice" });

  // Controls.
  const count = h("input", { type: "number", min: 1, max: 10000, step: 1, value: 10, "data-testid": "run-count", id: "run-count" });
  const runOne = h("button", { type: "button", "data-testid": "run-one" }, "Run one trial");
  const runN = h("button", { type: "button", "data-testid": "run-n" }, "Run N trials");
  const stop = h("button", { type: "button", "data-testid": "stop-run" }, "Stop run");
  const estop = h("button", { type: "button", class: "estop", "data-testid": "estop",
    title: "Stops every run of every session after its current trial" }, "Emergency stop (all runs)");
  const progress = h("progress", { "data-testid": "run-progress", value: 0, max: 1, hidden: true, "aria-label": "Run progress" });
  const progressText = h("span", { class: "progress-text", "aria-live": "polite" });
  const controls = h("section", { class: "panel controls", "aria-label": "Run controls" },
    runOne, field("N", count), runN, stop, estop, h("div", { class: "progress-row" }, progress, progressText));

  // The operator's reward, shown while a trial awaits it (the robot measured none).
  const promptTitle = h("h2", { id: "reward-prompt-title", "data-testid": "reward-prompt-trial" });
  const promptMeasured = h("p", { "data-testid": "reward-measured" });
  const rewardSlider = h("input", { type: "range", min: 0, max: 1, step: 0.01, value: 0.5, "data-testid": "reward-slider",
    "aria-label": "Reward (slider)" });
  const rewardInput = h("input", { type: "number", min: 0, max: 1, step: 0.01, value: 0.5, "data-testid": "reward-input",
    id: "reward-input", required: true });
  const rewardSubmit = h("button", { type: "submit", "data-testid": "reward-submit" }, "Enter reward");
  rewardSlider.addEventListener("input", () => { rewardInput.value = rewardSlider.value; });
  rewardInput.addEventListener("input", () => { rewardSlider.value = rewardInput.value; });
  let prompted: number | null = null;
  // The page checks the value itself (novalidate) so that a refusal is said in the notice line.
  const rewardForm = h("form", { class: "row", novalidate: true }, field("Reward, 0 (failed) to 1 (held firmly)", rewardInput), rewardSlider, rewardSubmit);
  const rewardPrompt = h("section", { class: "panel operator", "data-testid": "reward-prompt", role: "region",
    "aria-labelledby": "reward-prompt-title", hidden: true }, promptTitle, promptMeasured, rewardForm);

  // Charts.
  const reward = new RewardChart();
  const exploitation = new ExploitationChart();

  // Heatmap.
  const heatmap = new Heatmap("merit-heatmap", GRASP_DIMS);
  const dimSelect = (testid: string, value: number) => h("select", { "data-testid": testid },
    GRASP_DIMS.map((d, i) => h("option", { value: i, selected: i === value ? true : undefined }, d)));
  const dimX = dimSelect("merit-dim-x", 0);
  const dimY = dimSelect("merit-dim-y", 1);
  const quantity = h("select", { "data-testid": "merit-quantity" },
    h("option", { value: "merit" }, "merit M = μ + σ"), h("option", { value: "mean" }, "expected reward μ"),
    h("option", { value: "std" }, "σ"));
  const sliceInputs = GRASP_DIMS.map((d) => h("input", { type: "number", step: "any", "data-testid": `merit-at-${d}`, "aria-label": `slice point ${d}` }));
  let sliceAt: number[] | null = null; // null: through the best observation (the server's default)
  const throughBest = h("button", { type: "button", "data-testid": "merit-at-best" }, "Through the best grasp");
  const heatmapNote = h("p", { class: "hint", "aria-live": "polite" });
  const heatmapPanel = h("section", { class: "panel", "aria-labelledby": "heatmap-title" },
    h("h2", { id: "heatmap-title" }, "Merit landscape"),
    h("div", { class: "row" }, field("Horizontal", dimX), field("Vertical", dimY), field("Show", quantity)),
    h("fieldset", { class: "slice" }, h("legend", {}, "Slice point (the other four dimensions)"),
      GRASP_DIMS.map((d, i) => h("label", { class: "slice-dim" }, d, sliceInputs[i])), throughBest),
    heatmap.el, heatmapNote);

  // Trials.
  const trialBody = h("tbody");
  const trialTable = h("table", { class: "data trials", "data-testid": "trial-table" },
    h("caption", {}, "Trials (select one for its detail)"),
    h("thead", {}, h("tr", {}, ["#", "Reward", "Lifted", "Rise (m)", "Clutter contacts", "μ/M", "Converged", "Source"]
      .map((c) => h("th", { scope: "col" }, c)))), trialBody);
  const detail = h("section", { class: "panel detail", "data-testid": "trial-detail", "aria-live": "polite" },
    h("p", { class: "hint" }, "Select a trial in the table."));

  // Viewer and grasps.
  const viewer = h("iframe", { "data-testid": "viewer", title: "Rerun viewer: robot, scene, ECVDs and trajectories", src: "about:blank", loading: "lazy" });
  const viewerNote = h("p", { class: "hint" });
  const grasps = dropZone({
    testid: "grasps-drop", inputTestid: "grasps-file", messageTestid: "grasps-message",
    label: "Demonstrated grasps (CSV x,y,z,rx,ry,rz,reward, or JSON {\"grasps\": [...]})",
    accept: ".csv,.json",
    upload: async (file) => {
      const text = await file.text();
      const csv = file.name.toLowerCase().endsWith(".csv") || file.type === "text/csv";
      const out = await api.uploadGrasps(id, text, csv ? "text/csv" : "application/json");
      void refresh();
      return `Accepted: ${out.told} grasp(s) told to the learner, ${out.trials.length} run as trials.`;
    },
  });

  fill(root, h("div", { class: "session-view", "data-testid": "session-view", "data-session-id": id },
    h("p", {}, h("a", { href: "#/sessions" }, "← All sessions")), title, facts, notice, rewardPrompt, controls,
    h("div", { class: "charts" }, reward.el, exploitation.el),
    h("div", { class: "two-col" }, heatmapPanel,
      h("section", { class: "panel", "aria-labelledby": "viewer-title" }, h("h2", { id: "viewer-title" }, "3-D view"), viewer, viewerNote)),
    h("div", { class: "two-col" }, h("section", { class: "table-wrap" }, trialTable), detail),
    h("section", { class: "panel" }, h("h2", {}, "Add demonstrated grasps"), grasps.el)));

  /** A line above the controls: an error (red, announced) or the outcome of an action. */
  const say = (text: string, error = true) => {
    notice.textContent = text;
    notice.classList.toggle("info", !error);
  };
  const act = async (what: () => Promise<unknown>) => {
    say("");
    try {
      await what();
    } catch (e) {
      say(errorText(e));
    }
    void refreshSession();
  };
  runOne.addEventListener("click", () => act(async () => {
    runOne.disabled = true;
    try {
      const t = await api.runOne(id);
      if (t.failure) say(`Trial ${t.n} failed: ${t.failure}. The learner was not told.`);
      else if (t.awaiting_reward) say(`Trial ${t.n} ran; the robot measured no reward: enter it above.`, false);
      else say(`Trial ${t.n}: reward ${fmt(t.reward)}.`, false);
    } finally {
      runOne.disabled = false;
    }
    await refreshTrials();
  }));
  runN.addEventListener("click", () => act(async () => {
    const n = Number(count.value);
    if (!Number.isInteger(n) || n < 1) throw new Error("N: a whole number of trials from 1");
    await api.startRun(id, n);
  }));
  stop.addEventListener("click", () => act(async () => {
    if (!session?.active_run) throw new Error("No run is active.");
    await api.stopRun(id, session.active_run);
  }));
  rewardForm.addEventListener("submit", (e) => {
    e.preventDefault();
    void act(async () => {
      const n = prompted;
      const value = Number(rewardInput.value);
      if (n === null) throw new Error("No trial awaits a reward.");
      if (rewardInput.value.trim() === "" || !Number.isFinite(value) || value < 0 || value > 1) {
        throw new Error("Reward: a number from 0 to 1.");
      }
      rewardSubmit.disabled = true;
      try {
        const t = await api.enterReward(id, n, value);
        say(`Trial ${t.n}: reward ${fmt(t.reward)} entered; the learner was told.`, false);
      } finally {
        rewardSubmit.disabled = false;
      }
      await refreshTrials();
    });
  });
  estop.addEventListener("click", () => act(async () => {
    const out = await api.stopAll();
    say(`Emergency stop: ${out.stopped.length} run(s) told to stop after their current trial.`, false);
  }));

  // Heatmap refresh: one request at a time; a change meanwhile asks for another.
  let heatmapBusy = false, heatmapAgain = false;
  const refreshHeatmap = async () => {
    if (heatmapBusy) {
      heatmapAgain = true;
      return;
    }
    if (!session) return;
    heatmapBusy = true;
    try {
      let dx = Number(dimX.value), dy = Number(dimY.value);
      if (dx === dy) {
        dy = (dx + 1) % 6;
        dimY.value = String(dy);
      }
      const reflects = session.trials;
      const [slice, learner, next] = await Promise.all([
        api.sessionMerit(id, [dx, dy], HEATMAP_RESOLUTION, sliceAt ?? undefined),
        api.learner(session.learner_id),
        api.ask(session.learner_id).catch(() => null),
      ]);
      const points: Point[] = learner.observations.map((o) => ({ x: o.x, reward: o.reward, prior: o.source === "prior" }));
      heatmap.draw(slice, quantity.value as Quantity, points, next?.x ?? null, reflects);
      slice.at.forEach((v, i) => {
        const input = sliceInputs[i];
        input.disabled = i === dx || i === dy;
        if (document.activeElement !== input) input.value = v.toFixed(3);
      });
      heatmapNote.textContent = `Slice through ${sliceAt ? "the chosen point" : "the best grasp"}; ${learner.observations.length} observations` +
        (next ? `; next grasp at μ ${fmt(next.mean)}, σ ${fmt(next.std)}${next.converged ? " (converged)" : ""}.` : ".");
    } catch (e) {
      heatmapNote.textContent = `Cannot draw the landscape: ${errorText(e)}`;
    } finally {
      heatmapBusy = false;
      if (heatmapAgain) {
        heatmapAgain = false;
        void refreshHeatmap();
      }
    }
  };
  for (const s of [dimX, dimY, quantity]) s.addEventListener("change", () => void refreshHeatmap());
  sliceInputs.forEach((input) => input.addEventListener("change", () => {
    sliceAt = sliceInputs.map((i) => Number(i.value));
    void refreshHeatmap();
  }));
  throughBest.addEventListener("click", () => {
    sliceAt = null;
    void refreshHeatmap();
  });

  const showSession = (s: SessionOut) => {
    session = s;
    facts.textContent = `Scene ${s.scene} · seed ${s.seed} · backend ${s.backend} · ` +
      `arm limits ${s.limits === "real" ? "the real PA-10's" : s.limits === "simulator" ? "the simulator's" : "the driver's"} · ${s.trials} trials · ` +
      `demonstrated grasps ${s.use_demonstrations ? "on" : "off"} · ` +
      `reach skill ${s.demonstration ? `from demonstration ${s.demonstration.slice(0, 8)}` : "from the scene's demonstration"} · ` +
      `oracle ${s.oracle ? `${fmt(s.oracle.mean)} ± ${fmt(s.oracle.std)}` : "not measured"} · learner ${s.learner_id.slice(0, 8)}`;
    const oracle = s.oracle?.mean ?? null;
    if (oracle !== (reward.el.dataset.oracle === undefined ? null : Number(reward.el.dataset.oracle))) {
      reward.setOracle(oracle);
      if (trials.length) reward.update(trials);
    }
    const run = s.runs.find((r) => r.id === s.active_run);
    showProgress(run ? { completed: run.completed, requested: run.requested, state: run.state, awaiting_reward: run.awaiting_reward } : null);
    stop.disabled = !run;
    const waiting = s.awaiting_reward !== null && s.awaiting_reward !== undefined;
    runN.disabled = !!run || waiting;
    runOne.disabled = !!run || waiting;
    showPrompt(waiting ? s.awaiting_reward ?? null : null);
    pointViewer();
  };
  /** The prompt for trial `n`'s reward with what the robot measured; hidden for null. */
  const showPrompt = (n: number | null) => {
    rewardPrompt.hidden = n === null;
    rewardPrompt.dataset.trial = n === null ? "" : String(n);
    if (n === null) {
      prompted = null;
      return;
    }
    if (prompted !== n) {
      rewardInput.value = rewardSlider.value = "0.5";
      prompted = n;
    }
    promptTitle.textContent = `Trial ${n} awaits your reward`;
    const t = trials.find((x) => x.n === n);
    promptMeasured.textContent = t
      ? `The robot measured no reward. It saw: ${t.lifted ? "lifted and held" : "not lifted"}; the object rose ${fmt(t.object_rise)} m; ` +
        `${t.held_at_end ? "in the hand at the end" : "not in the hand at the end"}${t.dropped ? "; dropped" : ""}` +
        `${t.clutter_contacts ? `; ${t.clutter_contacts} clutter contact(s)` : ""}. Judge the grasp and enter its reward.`
      : "The robot measured no reward. Judge the grasp and enter its reward.";
  };
  const showProgress = (p: { completed: number; requested: number; state: string; awaiting_reward?: number | null } | null) => {
    progress.hidden = !p;
    if (p) {
      progress.max = p.requested;
      progress.value = p.completed;
      const waiting = p.awaiting_reward ? ` — waiting for the reward of trial ${p.awaiting_reward}` : "";
      progressText.textContent = `Run: ${p.completed} of ${p.requested} trials (${p.state})${waiting}`;
      progress.dataset.awaitingReward = p.awaiting_reward ? String(p.awaiting_reward) : "";
    } else {
      progressText.textContent = "";
    }
  };
  let viewerSrc = "";
  const pointViewer = () => {
    const url = session?.rerun_url;
    const src = url ? `/viewer/?url=${encodeURIComponent(selected ? `${url}#when=trial@${selected}` : url)}` : "/viewer/";
    viewerNote.textContent = url ? (selected ? `Showing trial ${selected}.` : "Following the session's stream.")
      : "This server has no live stream for the viewer (started without gRPC).";
    if (src !== viewerSrc) {
      viewerSrc = src;
      viewer.src = src;
    }
  };

  const showTrials = () => {
    reward.update(trials);
    exploitation.update(trials);
    if (session) showPrompt(session.awaiting_reward ?? null);
    fill(trialBody, [...trials].reverse().map((t) => h("tr", {
      "data-testid": "trial-row", "data-trial": t.n, tabindex: 0, "aria-selected": t.n === selected ? "true" : "false",
      onclick: () => void openTrial(t.n),
      onkeydown: (e: KeyboardEvent) => {
        if (e.key === "Enter" || e.key === " ") {
          e.preventDefault();
          void openTrial(t.n);
        }
      },
    }, h("td", {}, t.n),
      t.failure
        ? h("td", { class: "failed", title: t.failure, "data-testid": "trial-failed" }, "failed")
        : t.awaiting_reward
          ? h("td", { class: "awaiting", title: "awaits the operator's reward", "data-testid": "trial-awaiting" }, "awaiting")
          : h("td", { class: "num", "data-testid": "trial-reward" }, fmt(t.reward)),
      h("td", {}, t.lifted ? "yes" : "no"),
      h("td", { class: "num" }, fmt(t.object_rise)), h("td", { class: "num" }, t.clutter_contacts),
      h("td", { class: "num" }, fmt(t.exploitation)), h("td", {}, t.converged ? "yes" : "no"),
      h("td", {}, t.uploaded ? "uploaded" : t.run ? "run" : "single"))));
  };

  const openTrial = async (n: number) => {
    selected = n;
    for (const r of trialBody.querySelectorAll("tr")) r.setAttribute("aria-selected", r.dataset.trial === String(n) ? "true" : "false");
    pointViewer();
    try {
      const t = await api.trial(id, n);
      if (selected === n) showDetail(t);
    } catch (e) {
      fill(detail, h("p", { class: "error" }, `Cannot read trial ${n}: ${errorText(e)}`));
    }
  };
  const showDetail = (t: TrialDetailOut) => {
    detail.dataset.trial = String(t.n);
    const row = (k: string, v: string | number) => h("tr", {}, h("th", { scope: "row" }, k), h("td", {}, String(v)));
    fill(detail, h("h2", {}, `Trial ${t.n}`),
      h("table", { class: "kv" }, h("tbody", {},
        row("Grasp (object frame)", GRASP_DIMS.map((d, i) => `${d} ${t.grasp[i].toFixed(3)}`).join(", ")),
        row("Reward", t.failure ? `none: the trial failed (${t.failure}); the learner was not told`
          : t.awaiting_reward ? "none yet: the robot measured none; it awaits the operator's"
          : `${fmt(t.reward)}${t.reward_entered_at ? ` (entered by the operator at ${t.reward_entered_at})` : ""}`),
        row("At selection", `μ ${fmt(t.mean)}, σ ${fmt(t.std)}, M ${fmt(t.merit)}, μ/M ${fmt(t.exploitation)}, ${t.maxima} maxima${t.converged ? ", converged" : ""}`),
        row("Lift", `${t.lifted ? "lifted and held" : "not lifted"}; rose ${fmt(t.object_rise)} m; ${t.held_at_end ? "in the hand at the end" : "not in the hand at the end"}${t.dropped ? "; dropped" : ""}${t.aborted ? "; reach aborted" : ""}`),
        row("Clutter contacts", `${t.clutter_contacts}${t.clutter_objects.length ? ` (${t.clutter_objects.join(", ")})` : ""}`),
        row("Reverse check", t.reverse_check_hit === null || t.reverse_check_hit === undefined ? "not run" :
          t.reverse_check_hit ? "the unreactive approach would have hit clutter" : "the unreactive approach would have been clear"),
        row("Pose support", fmt(t.pose_support, 1)),
        row("Seed", t.seed),
        row("Times (s)", `ask ${fmt(t.timings.ask)}, observe ${fmt(t.timings.observe)}, plan ${fmt(t.timings.plan)}, execute ${fmt(t.timings.execute)}, total ${fmt(t.timings.total)}; simulated ${fmt(t.timings.trial_time, 2)}`),
        row("Committed", t.created_at))));
  };

  const refreshSession = async () => {
    try {
      showSession(await api.session(id));
    } catch (e) {
      say(`Cannot read the session: ${errorText(e)}`);
    }
  };
  // New trials only: a committed trial never changes, except one awaiting the operator's reward
  // (always the last), which is read again.
  let trialsBusy = false, trialsAgain = false;
  const refreshTrials = async () => {
    if (trialsBusy) {
      trialsAgain = true;
      return;
    }
    trialsBusy = true;
    try {
      const waiting = trials.findIndex((t) => t.awaiting_reward);
      const kept = waiting >= 0 ? trials.slice(0, waiting) : trials;
      const more = await allTrials(id, kept.length);
      if (more.length || kept.length !== trials.length) {
        trials = kept.concat(more);
        showTrials();
      }
    } catch (e) {
      say(`Cannot read the trials: ${errorText(e)}`);
    } finally {
      trialsBusy = false;
      if (trialsAgain) {
        trialsAgain = false;
        void refreshTrials();
      }
    }
    await refreshSession();
    void refreshHeatmap();
  };
  const refresh = async () => {
    trials = [];
    await refreshSession();
    const all = await allTrials(id).catch((e) => {
      say(`Cannot read the trials: ${errorText(e)}`);
      return [] as TrialOut[];
    });
    trials = all;
    showTrials();
    void refreshHeatmap();
  };
  void refresh();

  return {
    session: id,
    resync: () => void refresh(),
    onEvent: (e: SessionEvent) => {
      if (e.type === "run_progress") {
        showProgress(e.state === "running" ? e : null);
        if (e.state !== "running") void refreshSession();
      } else if (e.type === "trial_finished" || e.type === "trial_awaiting_reward") {
        void refreshTrials();
      } else if (e.type === "trial_failed") {
        say(`Trial ${e.n} could not run: ${e.error}`);
      } else if (e.type === "session_state") {
        void refreshSession();
      } else if (e.type === "trial_started") {
        progressText.textContent = `${progressText.textContent?.split(" — ")[0] ?? ""} — trial ${e.n} running…`;
      }
    },
    leave: () => {
      reward.destroy();
      exploitation.destroy();
    },
  };
}
