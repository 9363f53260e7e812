// #/learners: the ask/tell learners — create one, ask, tell by hand, see its merit plot; the
// learners behind sessions are listed too, read-only.
import uPlot from "uplot";
import { api, errorText } from "../api/client";
import type { CreateLearnerRequest, LearnerDetail, LearnerSummary, SessionOut } from "../api/types";
import { field, fill, fmt, h } from "../dom";
import { Heatmap } from "../components/heatmap";
import type { Page } from "../router";

function numbers(text: string, what: string): number[] {
  const parts = text.split(",").map((p) => p.trim()).filter((p) => p !== "").map(Number);
  if (parts.some((p) => !Number.isFinite(p))) throw new Error(`${what}: comma-separated numbers`);
  return parts;
}

/** A learner's settings and size in one line. */
function describe(l: LearnerSummary): string {
  const hp = l.hyperparameters;
  return `${l.dim} dimensions; σ_a ${fmt(hp.signal_std)}, σ_s ${fmt(hp.noise_std)}, widths ` +
    `${hp.kernel_widths.map((w) => w.toFixed(3)).join(", ")}${hp.fit_widths ? " (fitted)" : ""}; ${l.observation_count} observations.`;
}

export function learnersPage(root: HTMLElement): Page {
  const listBody = h("tbody");
  const table = h("table", { class: "data", "data-testid": "learners-table" },
    h("caption", {}, "Learners"),
    h("thead", {}, h("tr", {}, ["Learner", "Dims", "Observations", "Best μ", "Owner"].map((c) => h("th", { scope: "col" }, c)))),
    listBody);
  const detail = h("section", { class: "panel", "data-testid": "learner-detail", "aria-live": "polite" },
    h("p", { class: "hint" }, "Select a learner."));
  const status = h("p", { role: "status" });
  let selected: string | null = null;
  let owners = new Map<string, SessionOut>();

  const load = async () => {
    try {
      const [learners, sessions] = await Promise.all([api.learners(), api.sessions()]);
      owners = new Map(sessions.map((s) => [s.learner_id, s]));
      fill(listBody, learners.length ? learners.map(row) : h("tr", {}, h("td", { colspan: 5 }, "No learners yet.")));
      status.textContent = "";
    } catch (e) {
      status.textContent = `Cannot list the learners: ${errorText(e)}`;
    }
  };
  const row = (l: LearnerSummary) => {
    const owner = owners.get(l.id);
    return h("tr", { "data-testid": "learner-row", "data-learner-id": l.id, "data-read-only": owner ? "true" : "false" },
      h("td", {}, h("button", { type: "button", class: "link", onclick: () => void open(l.id) }, l.id.slice(0, 8))),
      h("td", { class: "num" }, l.dim), h("td", { class: "num" }, l.observation_count),
      h("td", { class: "num" }, fmt(l.best?.mean)),
      h("td", {}, owner ? h("a", { href: `#/sessions/${owner.id}` }, `session ${owner.id.slice(0, 8)} (read-only)`) : "ask/tell"));
  };

  const open = async (id: string) => {
    selected = id;
    try {
      const l = await api.learner(id);
      if (selected === id) showLearner(l);
    } catch (e) {
      fill(detail, h("p", { class: "error" }, errorText(e)));
    }
  };

  let plot: uPlot | null = null;
  const showLearner = (l: LearnerDetail) => {
    plot?.destroy();
    plot = null;
    const owner = owners.get(l.id);
    const facts = h("p", { class: "facts" }, describe(l));
    const message = h("p", { class: "form-message", role: "status", "data-testid": "learner-message" });
    const plotSlot = h("div", { class: "learner-plot", "data-testid": "learner-merit" });
    const names = l.bounds.map((_, i) => `x${i}`);
    const dimX = h("select", { "data-testid": "learner-dim-x" }, names.map((n, i) => h("option", { value: i }, n)));
    const dimY = h("select", { "data-testid": "learner-dim-y" }, names.map((n, i) => h("option", { value: i, selected: i === 1 ? true : undefined }, n)));
    let next: number[] | null = null;
    const drawMerit = async () => {
      try {
        const dims = l.dim === 1 ? [0] : [Number(dimX.value), Number(dimY.value)];
        if (dims.length === 2 && dims[0] === dims[1]) throw new Error("choose two different dimensions");
        const slice = await api.learnerMerit(l.id, dims, l.dim === 1 ? 128 : 48);
        const fresh = await api.learner(l.id);
        plot?.destroy();
        plot = null;
        if (dims.length === 1) {
          const x = slice.axes[0];
          fill(plotSlot);
          plot = new uPlot({
            width: Math.max(280, plotSlot.clientWidth || 420), height: 260, scales: { x: { time: false } },
            series: [{ label: names[0] }, { label: "μ", stroke: "#9333ea" }, { label: "μ − σ", stroke: "#c4b5fd" },
              { label: "μ + σ = M", stroke: "#16a34a", width: 2 }],
          }, [x, slice.mean, slice.mean.map((m, i) => m - slice.std[i]), slice.merit], plotSlot);
        } else {
          const heat = new Heatmap("learner-heatmap", names);
          fill(plotSlot, heat.el);
          heat.draw(slice, "merit", fresh.observations.map((o) => ({ x: o.x, reward: o.reward, prior: o.source === "prior" })), next,
            fresh.observations.filter((o) => o.source === "trial").length);
        }
      } catch (e) {
        fill(plotSlot, h("p", { class: "error" }, `Cannot plot the merit: ${errorText(e)}`));
      }
    };
    dimX.addEventListener("change", () => void drawMerit());
    dimY.addEventListener("change", () => void drawMerit());

    const ask = h("button", { type: "button", "data-testid": "learner-ask" }, "Ask for the next action");
    const tellX = h("input", { type: "text", "data-testid": "learner-tell-x", placeholder: l.bounds.map((b) => ((b[0] + b[1]) / 2).toFixed(2)).join(", ") });
    const tellR = h("input", { type: "number", min: 0, max: 1, step: "any", "data-testid": "learner-tell-reward" });
    const tell = h("button", { type: "submit", "data-testid": "learner-tell" }, "Tell");
    const del = h("button", { type: "button", class: "danger", "data-testid": "learner-delete" }, "Delete learner");
    ask.addEventListener("click", async () => {
      try {
        const a = await api.ask(l.id);
        next = a.x;
        tellX.value = a.x.map((v) => v.toFixed(4)).join(", ");
        message.dataset.status = "accepted";
        message.textContent = `Next: x = [${a.x.map((v) => v.toFixed(3)).join(", ")}], μ ${fmt(a.mean)}, σ ${fmt(a.std)}, M ${fmt(a.merit)}, ` +
          `μ/M ${fmt(a.exploitation)}, ${a.maxima} maxima${a.converged ? ", converged" : ""} (${fmt(a.elapsed_ms, 1)} ms).`;
        void drawMerit();
      } catch (e) {
        message.dataset.status = "rejected";
        message.textContent = errorText(e);
      }
    });
    const tellForm = h("form", { class: "row", "aria-label": "Tell a reward" },
      field("Action x (comma-separated)", tellX), field("Reward in [0, 1]", tellR), tell);
    tellForm.addEventListener("submit", async (e) => {
      e.preventDefault();
      try {
        const s = await api.tell(l.id, numbers(tellX.value, "x"), Number(tellR.value));
        message.dataset.status = "accepted";
        message.textContent = `Told: ${s.observation_count} observations, best μ ${fmt(s.best?.mean)}.`;
        facts.textContent = describe(s);
        next = null; // the asked action has been tried
        void drawMerit();
        void load();
      } catch (err) {
        message.dataset.status = "rejected";
        message.textContent = errorText(err);
      }
    });
    del.addEventListener("click", async () => {
      try {
        await api.deleteLearner(l.id);
        fill(detail, h("p", { class: "hint" }, "Deleted."));
        void load();
      } catch (e) {
        message.dataset.status = "rejected";
        message.textContent = errorText(e);
      }
    });
    fill(detail, h("h2", {}, `Learner ${l.id.slice(0, 8)}`), facts,
      owner ? h("p", { class: "notice" }, "This learner belongs to ", h("a", { href: `#/sessions/${owner.id}` }, `session ${owner.id.slice(0, 8)}`),
        "; it is shown read-only (the session tells it).") : h("div", {}, h("div", { class: "row" }, ask, del), tellForm),
      message,
      l.dim >= 2 ? h("div", { class: "row" }, field("Horizontal", dimX), field("Vertical", dimY)) : null,
      plotSlot);
    void drawMerit();
  };

  const bounds = h("input", { type: "text", value: "0,1; 0,1", "data-testid": "new-learner-bounds", spellcheck: "false" });
  const sigma = h("input", { type: "number", step: "any", min: 0, placeholder: "0.75", "data-testid": "new-learner-sigma-a" });
  const noise = h("input", { type: "number", step: "any", min: 0, placeholder: "0.1", "data-testid": "new-learner-noise" });
  const widths = h("input", { type: "text", placeholder: "15 % of each range", "data-testid": "new-learner-widths" });
  const createMessage = h("p", { class: "form-message", role: "status", "data-testid": "new-learner-message" });
  const create = h("form", { class: "panel", "data-testid": "new-learner", "aria-labelledby": "new-learner-title" },
    h("h2", { id: "new-learner-title" }, "New learner"),
    field("Bounds", bounds, "lo,hi per dimension, separated by semicolons"),
    field("σ_a", sigma), field("Noise σ_s", noise), field("Kernel widths (comma-separated)", widths),
    h("button", { type: "submit", "data-testid": "new-learner-submit" }, "Create learner"), createMessage);
  create.addEventListener("submit", async (e) => {
    e.preventDefault();
    try {
      const req: CreateLearnerRequest = {
        bounds: bounds.value.split(";").map((b) => {
          const [lo, hi] = numbers(b, "bounds");
          return [lo, hi] as [number, number];
        }),
      };
      if (sigma.value.trim()) req.signal_std = Number(sigma.value);
      if (noise.value.trim()) req.noise_std = Number(noise.value);
      if (widths.value.trim()) req.kernel_widths = numbers(widths.value, "kernel widths");
      const l = await api.createLearner(req);
      createMessage.dataset.status = "accepted";
      createMessage.textContent = `Created learner ${l.id.slice(0, 8)}.`;
      await load();
      void open(l.id);
    } catch (err) {
      createMessage.dataset.status = "rejected";
      createMessage.textContent = errorText(err);
    }
  });

  fill(root, h("div", { "data-testid": "learners-page" }, h("h1", {}, "Learners"),
    h("div", { class: "two-col" }, h("section", {}, table, status, create), detail)));
  void load();
  return {
    session: null,
    resync: () => {
      void load();
      if (selected) void open(selected);
    },
    leave: () => plot?.destroy(),
  };
}
