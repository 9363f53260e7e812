// Vite settings of the dashboard. `server/build.rs` runs `vite build --outDir $OUT_DIR/dashboard`;
// `npm run dev` serves it with the API proxied to a running `grasplab serve` (GRASPLAB_URL,
// default http://127.0.0.1:8080).
import { defineConfig } from "vite";

const api = process.env.GRASPLAB_URL ?? "http://127.0.0.1:8080";

export default defineConfig({
  base: "/",
  build: {
    target: "es2022",
    // The bundle is embedded in the server binary: keep it one small script and one stylesheet.
    assetsInlineLimit: 0,
    chunkSizeWarningLimit: 200,
    sourcemap: false,
  },
  server: {
    proxy: {
      "/api": { target: api, ws: true },
      "/viewer": { target: api },
    },
  },
});
