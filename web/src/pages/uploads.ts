// #/uploads: a demonstration motion (CSV/JSON/C3D), a scene (TOML) or an ECVD cloud (PLY), each
// dropped or chosen; the server validates it and its message appears beside the zone. A refused
// file changes nothing on the server.
import { api } from "../api/client";
import { field, fill, fmt, h } from "../dom";
import { dropZone } from "../components/dropzone";
import type { Page } from "../router";

/** A scene name from a file name: `My Scene.toml` → `my-scene`. */
function sceneNameOf(file: string): string {
  return file.replace(/\.toml$/i, "").toLowerCase().replace(/[^a-z0-9-]+/g, "-").replace(/^-+|-+$/g, "").slice(0, 64);
}

export function uploadsPage(root: HTMLElement): Page {
  const motion = dropZone({
    testid: "upload-motion-drop", inputTestid: "upload-motion", messageTestid: "upload-motion-message",
    label: "Demonstration motion (CSV, JSON or C3D)", accept: ".csv,.json,.c3d",
    upload: async (file) => {
      const d = await api.uploadDemonstration(file);
      return `Accepted ${d.file_name} as demonstration ${d.id}: ${d.samples} samples over ${fmt(d.duration, 2)} s, ` +
        `${d.fingers} fingers; skill fit RMSE ${fmt(d.fit.position_rmse, 4)} m, ${fmt(d.fit.orientation_rmse, 4)} rad.`;
    },
  });

  const sceneName = h("input", { type: "text", pattern: "[a-z0-9-]{1,64}", placeholder: "from the file name", "data-testid": "upload-scene-name", spellcheck: "false" });
  const scene = dropZone({
    testid: "upload-scene-drop", inputTestid: "upload-scene", messageTestid: "upload-scene-message",
    label: "Scene (TOML, format in scenes/README.md)", accept: ".toml",
    upload: async (file) => {
      const name = sceneName.value.trim() || sceneNameOf(file.name);
      const s = await api.uploadScene(name, await file.text());
      void loadScenes();
      const warnings = s.warnings.length ? ` Warnings: ${s.warnings.map((w) => `${w.field}: ${w.message}`).join("; ")}.` : "";
      return `Accepted scene ${s.name} (target ${s.target}, cameras ${s.cameras.join(", ")}).${warnings}`;
    },
  });

  const ecvdScene = h("select", { "data-testid": "upload-ecvd-scene" });
  const ecvd = dropZone({
    testid: "upload-ecvd-drop", inputTestid: "upload-ecvd", messageTestid: "upload-ecvd-message",
    label: "ECVD cloud (PLY, world frame)", accept: ".ply",
    upload: async (file) => {
      const r = await api.uploadEcvd(ecvdScene.value, await file.arrayBuffer());
      const pose = r.pose ? `target located at (${r.pose.position.map((v) => v.toFixed(3)).join(", ")}) m, ` +
        `${r.pose.inliers} inliers, residual ${fmt(r.pose.residual, 4)} m` : `target not located: ${r.pose_error}`;
      return `Accepted ${r.count} descriptors as ${r.id} for ${ecvdScene.value}; ${pose}.`;
    },
  });
  const loadScenes = async () => {
    const scenes = await api.scenes().catch(() => []);
    const keep = ecvdScene.value;
    fill(ecvdScene, scenes.filter((s) => !s.error).map((s) => h("option", { value: s.name }, s.name)));
    if (keep) ecvdScene.value = keep;
  };
  void loadScenes();

  fill(root, h("h1", {}, "Uploads"),
    h("p", {}, "Every file is checked by the server; a refused file changes nothing, and the reason appears next to it. " +
      "Demonstrated grasps for a session are added on the session's page."),
    h("div", { class: "uploads" },
      h("section", { class: "panel" }, h("h2", {}, "Motion"), motion.el),
      h("section", { class: "panel" }, h("h2", {}, "Scene"), field("Scene name", sceneName, "[a-z0-9-], not yet taken"), scene.el),
      h("section", { class: "panel" }, h("h2", {}, "ECVD cloud"), field("For scene", ecvdScene), ecvd.el)));
  return { session: null, resync: () => void loadScenes(), leave: () => {} };
}
