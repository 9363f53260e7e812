// A top view of a scene for the new-session form: each object's parts as footprints (the target
// filled) and the ECVDs a camera reports as short strokes along their directions.
import { h } from "../dom";
import type { CloudOut, SceneDetail } from "../api/types";

type Vec3 = [number, number, number];
type Quat = [number, number, number, number]; // [x, y, z, w]
interface Pose { position: Vec3; quaternion: Quat }
interface Shape { kind: string; half_extents?: Vec3; radius?: number; half_length?: number }
interface Part { shape: Shape; world_from_part: Pose }
interface SceneObject { name: string; target: boolean; parts: Part[] }

function rotate(q: Quat, v: Vec3): Vec3 {
  const [x, y, z, w] = q;
  const [vx, vy, vz] = v;
  // v' = v + 2w(q×v) + 2 q×(q×v)
  const tx = 2 * (y * vz - z * vy), ty = 2 * (z * vx - x * vz), tz = 2 * (x * vy - y * vx);
  return [vx + w * tx + (y * tz - z * ty), vy + w * ty + (z * tx - x * tz), vz + w * tz + (x * ty - y * tx)];
}

/** Top-view outline points of a part, world x-y. */
function footprint(part: Part): [number, number][] {
  const { shape, world_from_part: pose } = part;
  const at = (v: Vec3): [number, number] => {
    const r = rotate(pose.quaternion, v);
    return [pose.position[0] + r[0], pose.position[1] + r[1]];
  };
  if (shape.kind === "box" && shape.half_extents) {
    const [a, b, c] = shape.half_extents;
    const corners: Vec3[] = [];
    for (const sx of [-1, 1]) for (const sy of [-1, 1]) for (const sz of [-1, 1]) corners.push([sx * a, sy * b, sz * c]);
    return hull(corners.map(at));
  }
  const r = shape.radius ?? 0.02;
  const hl = shape.half_length ?? 0;
  const ring: Vec3[] = [];
  for (let k = 0; k < 16; k++) {
    const t = (k / 16) * 2 * Math.PI;
    for (const z of shape.kind === "sphere" ? [0] : [-hl, hl]) ring.push([r * Math.cos(t), r * Math.sin(t), z]);
    if (shape.kind === "capsule") for (const z of [-hl - r, hl + r]) ring.push([0, 0, z]);
  }
  return hull(ring.map(at));
}

/** Convex hull (monotone chain). */
function hull(pts: [number, number][]): [number, number][] {
  const p = [...pts].sort((a, b) => a[0] - b[0] || a[1] - b[1]);
  const cross = (o: number[], a: number[], b: number[]) => (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
  const lower: [number, number][] = [], upper: [number, number][] = [];
  for (const q of p) {
    while (lower.length >= 2 && cross(lower[lower.length - 2], lower[lower.length - 1], q) <= 0) lower.pop();
    lower.push(q);
  }
  for (const q of p.reverse()) {
    while (upper.length >= 2 && cross(upper[upper.length - 2], upper[upper.length - 1], q) <= 0) upper.pop();
    upper.push(q);
  }
  return lower.slice(0, -1).concat(upper.slice(0, -1));
}

const W = 320, H = 240;

/** Draws `scene` and `cloud` into a new element (data-testid=scene-preview). */
export function scenePreview(scene: SceneDetail, cloud: CloudOut | null): HTMLElement {
  const geometry = scene.geometry as { objects?: SceneObject[] };
  const objects = geometry.objects ?? [];
  const shapes = objects.flatMap((o) => o.parts.map((p) => ({ o, pts: footprint(p) })));
  let xs = shapes.flatMap((s) => s.pts.map((p) => p[0]));
  let ys = shapes.flatMap((s) => s.pts.map((p) => p[1]));
  if (xs.length === 0) { xs = [-0.3, 0.3]; ys = [-0.3, 0.3]; }
  const margin = 0.06;
  const x0 = Math.min(...xs) - margin, x1 = Math.max(...xs) + margin;
  const y0 = Math.min(...ys) - margin, y1 = Math.max(...ys) + margin;
  const scale = Math.min(W / (x1 - x0), H / (y1 - y0));
  const px = (x: number) => W / 2 + (x - (x0 + x1) / 2) * scale;
  const py = (y: number) => H / 2 - (y - (y0 + y1) / 2) * scale;
  const canvas = h("canvas", { width: W, height: H, class: "scene-canvas" });
  const ctx = canvas.getContext("2d")!;
  ctx.fillStyle = "#f5f1e8";
  ctx.fillRect(0, 0, W, H);
  for (const { o, pts } of shapes) {
    ctx.beginPath();
    pts.forEach(([x, y], k) => (k === 0 ? ctx.moveTo(px(x), py(y)) : ctx.lineTo(px(x), py(y))));
    ctx.closePath();
    ctx.fillStyle = o.target ? "rgba(37, 99, 235, 0.55)" : "rgba(120, 120, 120, 0.45)";
    ctx.fill();
    ctx.strokeStyle = o.target ? "#1e40af" : "#555";
    ctx.stroke();
  }
  let shown = 0;
  if (cloud) {
    ctx.strokeStyle = "rgba(220, 38, 38, 0.8)";
    ctx.lineWidth = 1;
    for (const e of cloud.ecvds as unknown as { position: Vec3; direction: Vec3 }[]) {
      const [x, y] = e.position;
      if (x < x0 || x > x1 || y < y0 || y > y1) continue;
      const d = 0.006;
      ctx.beginPath();
      ctx.moveTo(px(x - d * e.direction[0]), py(y - d * e.direction[1]));
      ctx.lineTo(px(x + d * e.direction[0]), py(y + d * e.direction[1]));
      ctx.stroke();
      shown++;
    }
  }
  const names = objects.map((o) => (o.target ? `${o.name} (target)` : o.name)).join(", ");
  canvas.setAttribute("role", "img");
  canvas.setAttribute("aria-label", `Top view of ${scene.name}: ${names}`);
  return h("figure", { class: "scene-preview", "data-testid": "scene-preview", "data-scene": scene.name }, canvas,
    h("figcaption", {},
      h("strong", {}, scene.name), ` — ${scene.description}. Top view: `, names, ". ",
      cloud ? `${shown} of ${cloud.count} ECVDs (red) from camera ${scene.cameras[0] ?? "?"}.` : "No ECVDs."));
}
