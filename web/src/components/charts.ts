// The session's live charts (uPlot): reward per trial with its running mean and the scene's
// oracle when the server knows it, and the learner's exploitation μ/M at each selection.
// [data-points] carries the number of trials plotted, [data-oracle] the oracle drawn.
import uPlot from "uplot";
import "uplot/dist/uPlot.min.css";
import { h } from "../dom";
import type { TrialOut } from "../api/types";

const HEIGHT = 220;

abstract class TrialChart {
  readonly el: HTMLElement;
  private plot: uPlot | null = null;
  private observer: ResizeObserver;

  constructor(testid: string, private title: string) {
    this.el = h("figure", { class: "chart", "data-testid": testid, "data-points": 0, role: "img", "aria-label": title },
      h("figcaption", {}, title));
    this.observer = new ResizeObserver(() => this.resize());
    this.observer.observe(this.el);
  }

  protected abstract series(): uPlot.Series[];
  protected abstract data(trials: TrialOut[]): uPlot.AlignedData;
  protected abstract yRange(): [number, number];

  update(trials: TrialOut[]): void {
    const data = this.data(trials);
    if (!this.plot) {
      const [lo, hi] = this.yRange();
      this.plot = new uPlot({
        width: this.width(),
        height: HEIGHT,
        scales: { x: { time: false }, y: { range: [lo, hi] } },
        // Whole trial numbers only on the x axis.
        axes: [{ label: "trial", incrs: [1, 2, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000] }, {}],
        legend: { show: true },
        series: [{ label: "trial" }, ...this.series()],
      }, data, this.el);
    } else {
      this.plot.setData(data);
    }
    this.el.dataset.points = String(trials.length);
    this.el.setAttribute("aria-label", `${this.title}: ${trials.length} trials`);
  }

  private width(): number {
    return Math.max(240, this.el.clientWidth - 8);
  }

  private resize(): void {
    this.plot?.setSize({ width: this.width(), height: HEIGHT });
  }

  destroy(): void {
    this.observer.disconnect();
    this.plot?.destroy();
  }
}

const dots = { show: true, size: 6 };
const noLine = () => null;

export class RewardChart extends TrialChart {
  private oracle: number | null = null;

  constructor() {
    super("reward-chart", "Reward per trial, with its running mean and the scene's oracle");
  }
  /** The best re-evaluated mean reward of the scene (`bench landscape`), drawn as a line. */
  setOracle(oracle: number | null): void {
    this.oracle = oracle;
    if (oracle === null) delete this.el.dataset.oracle;
    else this.el.dataset.oracle = String(oracle);
  }
  protected series(): uPlot.Series[] {
    // The oracle and the mean first, so the rewards' dots are drawn on top of them.
    return [
      { label: "oracle", stroke: "#64748b", width: 1.5, dash: [6, 4], points: { show: false } },
      { label: "running mean", stroke: "#f97316", width: 2 },
      { label: "reward", stroke: "#2563eb", points: { show: true, size: 8, fill: "#2563eb" }, paths: noLine },
    ];
  }
  protected yRange(): [number, number] {
    return [0, 1];
  }
  protected data(trials: TrialOut[]): uPlot.AlignedData {
    // A failed trial (a robot fault, a refused motion) earned no reward, and one awaiting the
    // operator's has none yet: a gap, left out of the mean, as the learner has not heard of it.
    const unrewarded = (t: TrialOut) => !!t.failure || t.awaiting_reward;
    let sum = 0;
    let count = 0;
    const mean = trials.map((t) => {
      if (!unrewarded(t)) {
        sum += t.reward;
        count += 1;
      }
      return count ? sum / count : null;
    });
    const oracle = trials.map(() => this.oracle);
    return [trials.map((t) => t.n), oracle, mean, trials.map((t) => (unrewarded(t) ? null : t.reward))];
  }
}

export class ExploitationChart extends TrialChart {
  constructor() {
    super("exploitation-chart", "Exploitation μ/M and expected reward μ at each selection");
  }
  protected series(): uPlot.Series[] {
    return [
      { label: "exploitation μ/M", stroke: "#16a34a", width: 2, points: dots },
      { label: "μ", stroke: "#9333ea", dash: [4, 4] },
    ];
  }
  protected yRange(): [number, number] {
    return [0, 1.05];
  }
  protected data(trials: TrialOut[]): uPlot.AlignedData {
    return [trials.map((t) => t.n), trials.map((t) => t.exploitation), trials.map((t) => t.mean)];
  }
}
