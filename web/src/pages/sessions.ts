// #/sessions: the sessions list (scene, status, trials, best and last-10 reward, live progress)
// and the new-session form with its scene preview.
import { api, allTrials, errorText } from "../api/client";
import type { CreateSessionRequest, SessionOut, TrialOut } from "../api/types";
import { field, fill, fmt, h } from "../dom";
import { scenePreview } from "../components/scenePreview";
import type { Page } from "../router";

interface Rewards { trials: number; best: number | null; last10: number | null }

const REFRESH_MS = 2000;

export function sessionsPage(root: HTMLElement): Page {
  const rewards = new Map<string, Rewards>();
  const body = h("tbody");
  const status = h("p", { class: "status", role: "status" });
  const table = h("table", { "data-testid": "sessions-table", class: "data" },
    h("caption", {}, "Sessions"),
    h("thead", {}, h("tr", {}, ["Session", "Scene", "Status", "Trials", "Best reward", "Last-10 mean"].map((c) => h("th", { scope: "col" }, c)))),
    body);
  const form = newSessionForm();
  fill(root, h("h1", {}, "Sessions"), h("div", { class: "two-col" }, h("section", {}, table, status), form));

  let timer: number | undefined;
  let alive = true;
  const refresh = async () => {
    window.clearTimeout(timer);
    try {
      const sessions = await api.sessions();
      await Promise.all(sessions.map(async (s) => {
        const known = rewards.get(s.id);
        if (known && known.trials === s.trials) return;
        rewards.set(s.id, summarise(await allTrials(s.id)));
      }));
      fill(body, sessions.length ? sessions.map((s) => row(s, rewards.get(s.id))) :
        h("tr", {}, h("td", { colspan: 6 }, "No sessions yet: create one with the form.")));
      status.textContent = "";
    } catch (e) {
      status.textContent = `Could not read the sessions: ${errorText(e)}`;
    }
    if (alive) timer = window.setTimeout(refresh, REFRESH_MS);
  };
  void refresh();
  return {
    session: null,
    resync: () => void refresh(),
    leave: () => {
      alive = false;
      window.clearTimeout(timer);
    },
  };
}

function summarise(trials: TrialOut[]): Rewards {
  const rewards = trials.map((t) => t.reward);
  const last = rewards.slice(-10);
  return {
    trials: trials.length,
    best: rewards.length ? Math.max(...rewards) : null,
    last10: last.length ? last.reduce((a, b) => a + b, 0) / last.length : null,
  };
}

function sessionStatus(s: SessionOut): HTMLElement {
  const run = s.runs.find((r) => r.id === s.active_run);
  if (!run) {
    const last = s.runs[s.runs.length - 1];
    return h("span", { class: "state idle" }, last ? `idle (last run ${last.state})` : "idle");
  }
  return h("span", { class: "state running" }, `running ${run.completed}/${run.requested} `,
    h("progress", { value: run.completed, max: run.requested, "aria-label": `run progress of ${s.id}` }));
}

function row(s: SessionOut, r: Rewards | undefined): HTMLElement {
  return h("tr", { "data-testid": "session-row", "data-session-id": s.id },
    h("td", {}, h("a", { href: `#/sessions/${encodeURIComponent(s.id)}` }, s.id.slice(0, 8))),
    h("td", {}, s.scene),
    h("td", {}, sessionStatus(s)),
    h("td", { class: "num" }, s.trials),
    h("td", { class: "num" }, fmt(r?.best)),
    h("td", { class: "num" }, fmt(r?.last10)));
}

function newSessionForm(): HTMLElement {
  const scene = h("select", { "data-testid": "new-session-scene", required: true });
  const preview = h("div", { class: "preview-slot" }, h("p", { class: "hint" }, "Loading the scenes…"));
  const seed = h("input", { type: "number", min: 0, step: 1, value: 1, "data-testid": "new-session-seed", required: true });
  const demos = h("input", { type: "checkbox", checked: true, "data-testid": "new-session-use-demos" });
  const realLimits = h("input", { type: "checkbox", "data-testid": "new-session-real-limits" });
  const sigma = h("input", { type: "number", min: 0, step: "any", placeholder: "0.2", "data-testid": "new-session-sigma-a" });
  const noise = h("input", { type: "number", min: 0, step: "any", placeholder: "0.2", "data-testid": "new-session-noise" });
  const widths = h("input", { type: "text", value: "fit", "data-testid": "new-session-widths", spellcheck: "false" });
  const skill = h("select", { "data-testid": "new-session-demonstration" },
    h("option", { value: "" }, "The scene's own demonstration"));
  const motion = h("input", { type: "file", accept: ".csv,.json,.c3d", "data-testid": "new-session-motion" });
  const submit = h("button", { type: "submit", "data-testid": "new-session-submit" }, "Create session");
  const message = h("p", { class: "form-message", role: "status", "aria-live": "polite", "data-testid": "new-session-message" });

  let previewFor = "";
  const showPreview = async () => {
    const name = scene.value;
    if (!name || name === previewFor) return;
    previewFor = name;
    fill(preview, h("p", { class: "hint" }, `Loading ${name}…`));
    try {
      const [detail, cloud] = await Promise.all([api.scene(name), api.ecvd(name).catch(() => null)]);
      if (previewFor === name) fill(preview, scenePreview(detail, cloud));
    } catch (e) {
      if (previewFor === name) fill(preview, h("p", { class: "error", "data-testid": "scene-preview" }, `Cannot preview ${name}: ${errorText(e)}`));
    }
  };
  scene.addEventListener("change", () => void showPreview());
  api.scenes().then((scenes) => {
    fill(scene, scenes.map((s) => h("option", { value: s.name, disabled: s.error ? true : undefined },
      s.error ? `${s.name} (invalid: ${s.error})` : `${s.name} — ${s.description}`)));
    const first = scenes.find((s) => !s.error);
    if (first) scene.value = first.name;
    void showPreview();
  }, (e) => fill(preview, h("p", { class: "error" }, `Cannot list the scenes: ${errorText(e)}`)));
  api.demonstrations().then((demos) => {
    for (const d of demos) {
      skill.append(h("option", { value: d.id }, `${d.file_name} (${d.id.slice(0, 8)}, ${d.samples} samples)`));
    }
  }, () => { /* The scene's own demonstration stays available. */ });

  const form = h("form", { "data-testid": "new-session", class: "panel", "aria-labelledby": "new-session-title" },
    h("h2", { id: "new-session-title" }, "New session"),
    field("Scene", scene),
    preview,
    field("Seed", seed, "Object placements and sensor noise; 0 to 2^63 − 1."),
    h("label", { class: "check" }, demos, " Use the scene's demonstrated grasps as prior data"),
    h("label", { class: "check" }, realLimits,
      " Hold the simulated arm to the real PA-10's speed limits (reaches slowed as the lab's arm would run them)"),
    h("fieldset", {}, h("legend", {}, "Learner (empty = default)"),
      field("σ_a (prior std of the reward)", sigma),
      field("Noise σ_s", noise),
      field("Kernel widths", widths, "\"fit\", or six comma-separated widths x,y,z (m), rx,ry,rz (rad).")),
    h("fieldset", {}, h("legend", {}, "Reach-to-grasp skill"),
      field("Demonstration motion", skill, "The DMPs the session reaches with are learned from this demonstration."),
      field("…or upload a new one (CSV, JSON or C3D)", motion,
        "Checked by the server (its fit is shown) and then used by this session; it is listed under Uploads.")),
    submit, message);

  form.addEventListener("submit", async (e) => {
    e.preventDefault();
    const learner: NonNullable<CreateSessionRequest["learner"]> = {};
    try {
      if (sigma.value.trim()) learner.signal_std = Number(sigma.value);
      if (noise.value.trim()) learner.noise_std = Number(noise.value);
      const w = widths.value.trim();
      if (w && w !== "fit") {
        const parts = w.split(",").map((p) => Number(p.trim()));
        if (parts.length !== 6 || parts.some((p) => !Number.isFinite(p))) {
          throw new Error("Kernel widths: write \"fit\" or six comma-separated numbers");
        }
        learner.kernel_widths = parts;
      }
    } catch (err) {
      message.dataset.status = "rejected";
      message.textContent = errorText(err);
      return;
    }
    submit.disabled = true;
    message.dataset.status = "pending";
    message.textContent = "Creating…";
    try {
      const file = motion.files?.[0];
      let demonstration = skill.value || undefined;
      if (file) {
        const demo = await api.uploadDemonstration(file);
        skill.append(h("option", { value: demo.id }, `${demo.file_name} (${demo.id.slice(0, 8)}, ${demo.samples} samples)`));
        skill.value = demo.id;
        motion.value = "";
        demonstration = demo.id;
        message.textContent = `Motion ${demo.file_name} accepted (position RMSE ${fmt(demo.fit.position_rmse, 4)} m). Creating…`;
      }
      const req: CreateSessionRequest = {
        scene: scene.value,
        seed: Number(seed.value || 1),
        use_demonstrations: demos.checked,
        limits: realLimits.checked ? "real" : undefined,
        learner: Object.keys(learner).length ? learner : undefined,
        demonstration,
      };
      const created = await api.createSession(req);
      message.dataset.status = "accepted";
      location.hash = `#/sessions/${encodeURIComponent(created.id)}`;
    } catch (err) {
      message.dataset.status = "rejected";
      message.textContent = errorText(err);
    } finally {
      submit.disabled = false;
    }
  });
  return form;
}
