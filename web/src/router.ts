// Hash routing: #/sessions, #/sessions/ID, #/uploads, #/learners. Each page builds itself into the
// main element and says which session's events it watches (null: none, a health poll instead).
import type { SessionEvent } from "./api/types";

export interface Page {
  /** The session whose WebSocket the connection follows, or null. */
  session: string | null;
  /** Re-reads everything from the server (after the connection came back). */
  resync: () => void;
  /** A session event arrived. */
  onEvent?: (e: SessionEvent) => void;
  /** The page is left. */
  leave: () => void;
}

export type Route =
  | { name: "sessions" }
  | { name: "session"; id: string }
  | { name: "uploads" }
  | { name: "learners" };

export function parseRoute(hash: string): Route | null {
  const path = hash.replace(/^#/, "") || "/";
  if (path === "/" || path === "/sessions") return { name: "sessions" };
  const m = path.match(/^\/sessions\/([A-Za-z0-9_-]{1,64})$/);
  if (m) return { name: "session", id: m[1] };
  if (path === "/uploads") return { name: "uploads" };
  if (path === "/learners") return { name: "learners" };
  return null;
}
