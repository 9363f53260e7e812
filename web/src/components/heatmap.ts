// The merit landscape on a 2-D slice as a heatmap: a canvas image of the server's grid
// (`/merit`), with the tried grasps drawn on it and the next grasp marked. The page supplies the
// slice; this only draws. [data-trials] says how many trials the drawn landscape reflects,
// [data-dims] which two grasp parameters it spans.
import { h } from "../dom";
import { viridis } from "./colormap";
import type { MeritSlice } from "../api/types";

export type Quantity = "merit" | "mean" | "std";

export interface Point {
  x: number[];
  reward: number;
  prior: boolean;
}

const SIZE = 360;
const PAD = 56;
const RIGHT = 24;

/** A tick label: two decimals, and no "-0.00". */
function tick(v: number): string {
  const t = v.toFixed(2);
  return t === "-0.00" ? "0.00" : t;
}

export class Heatmap {
  readonly el: HTMLElement;
  private canvas: HTMLCanvasElement;
  private legend: HTMLElement;

  constructor(testid: string, private dimNames: readonly string[]) {
    this.canvas = h("canvas", { width: SIZE + PAD + RIGHT, height: SIZE + 40, class: "heatmap-canvas" });
    this.legend = h("div", { class: "heatmap-legend" });
    this.el = h("figure", { class: "heatmap", "data-testid": testid, "data-trials": "", role: "img",
      "aria-label": "merit landscape" }, this.canvas, this.legend);
  }

  draw(slice: MeritSlice, quantity: Quantity, points: Point[], next: number[] | null, trials: number): void {
    const [dx, dy] = slice.dims;
    const [ax, ay] = slice.axes;
    const values = slice[quantity];
    const nx = ax.length, ny = ay.length;
    let lo = Infinity, hi = -Infinity;
    for (const v of values) {
      if (v < lo) lo = v;
      if (v > hi) hi = v;
    }
    const span = hi > lo ? hi - lo : 1;
    const ctx = this.canvas.getContext("2d")!;
    ctx.clearRect(0, 0, this.canvas.width, this.canvas.height);
    // The grid, first dimension fastest, y up.
    const img = ctx.createImageData(nx, ny);
    for (let j = 0; j < ny; j++) {
      for (let i = 0; i < nx; i++) {
        const [r, g, b] = viridis((values[j * nx + i] - lo) / span);
        const o = ((ny - 1 - j) * nx + i) * 4;
        img.data[o] = r;
        img.data[o + 1] = g;
        img.data[o + 2] = b;
        img.data[o + 3] = 255;
      }
    }
    const tmp = document.createElement("canvas");
    tmp.width = nx;
    tmp.height = ny;
    tmp.getContext("2d")!.putImageData(img, 0, 0);
    ctx.imageSmoothingEnabled = true;
    ctx.drawImage(tmp, PAD, 0, SIZE, SIZE);

    const x0 = ax[0], x1 = ax[nx - 1], y0 = ay[0], y1 = ay[ny - 1];
    const px = (v: number) => PAD + ((v - x0) / (x1 - x0)) * SIZE;
    const py = (v: number) => SIZE - ((v - y0) / (y1 - y0)) * SIZE;

    ctx.fillStyle = "#222";
    ctx.font = "12px system-ui, sans-serif";
    ctx.textAlign = "center";
    for (const t of [0, 0.5, 1]) {
      const vx = x0 + t * (x1 - x0);
      ctx.fillText(tick(vx), px(vx), SIZE + 14);
    }
    ctx.fillText(this.dimNames[dx], PAD + SIZE / 2, SIZE + 32);
    ctx.textAlign = "right";
    for (const t of [0, 0.5, 1]) {
      const vy = y0 + t * (y1 - y0);
      ctx.fillText(tick(vy), PAD - 4, Math.min(SIZE - 2, Math.max(10, py(vy) + 4)));
    }
    ctx.save();
    ctx.translate(12, SIZE / 2);
    ctx.rotate(-Math.PI / 2);
    ctx.textAlign = "center";
    ctx.fillText(this.dimNames[dy], 0, 0);
    ctx.restore();

    // Tried grasps: circles (trials) and squares (prior data), filled by reward.
    for (const p of points) {
      const cx = px(p.x[dx]), cy = py(p.x[dy]);
      if (cx < PAD - 4 || cx > PAD + SIZE + 4 || cy < -4 || cy > SIZE + 4) continue;
      const shade = Math.round(255 * Math.min(1, Math.max(0, p.reward)));
      ctx.fillStyle = `rgb(255, ${shade}, ${shade})`;
      ctx.strokeStyle = "#000";
      ctx.lineWidth = 1.5;
      ctx.beginPath();
      if (p.prior) ctx.rect(cx - 4, cy - 4, 8, 8);
      else ctx.arc(cx, cy, 4.5, 0, 2 * Math.PI);
      ctx.fill();
      ctx.stroke();
    }
    if (next) {
      const cx = px(next[dx]), cy = py(next[dy]);
      ctx.strokeStyle = "#ff1744";
      ctx.lineWidth = 3;
      ctx.beginPath();
      ctx.moveTo(cx - 8, cy - 8);
      ctx.lineTo(cx + 8, cy + 8);
      ctx.moveTo(cx + 8, cy - 8);
      ctx.lineTo(cx - 8, cy + 8);
      ctx.stroke();
    }
    const names: Record<Quantity, string> = { merit: "merit M = μ + σ", mean: "expected reward μ", std: "σ" };
    this.legend.replaceChildren(
      h("span", { class: "ramp" }),
      h("span", {}, `${names[quantity]}: ${lo.toFixed(3)} (dark) … ${hi.toFixed(3)} (bright). `),
      h("span", {}, "○ trial, □ prior grasp (white = reward 1, red = 0), ✕ next grasp."),
    );
    this.el.dataset.trials = String(trials);
    this.el.dataset.dims = `${dx},${dy}`;
    this.el.setAttribute("aria-label",
      `${names[quantity]} over ${this.dimNames[dx]} and ${this.dimNames[dy]}, from ${lo.toFixed(3)} to ${hi.toFixed(3)}, after ${trials} trials`);
  }
}
