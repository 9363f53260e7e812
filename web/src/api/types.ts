// The API's types, generated at build time from the committed OpenAPI document
// (src/api/openapi.json → generated/api.d.ts by openapi-typescript); nothing here restates them.
import type { components } from "../../generated/api";

type Schemas = components["schemas"];

export type SceneListItem = Schemas["SceneListItem"];
export type SceneDetail = Schemas["SceneDetail"];
export type CloudOut = Schemas["CloudOut"];
export type CreateSessionRequest = Schemas["CreateSessionRequest"];
/** A session; `rerun_url` is the viewer's stream (in the document once the viewer's routes are
 * merged — the optional field keeps this compiling against the document before that). */
export type SessionOut = Schemas["SessionOut"] & { rerun_url?: string | null };
export type RunOut = Schemas["RunOut"];
export type TrialOut = Schemas["TrialOut"];
export type TrialDetailOut = Schemas["TrialDetailOut"];
export type TrialPage = Schemas["TrialPage"];
export type MeritSlice = Schemas["MeritSlice"];
export type GraspUploadOut = Schemas["GraspUploadOut"];
export type LearnerSummary = Schemas["LearnerSummary"];
export type LearnerDetail = Schemas["LearnerDetail"];
export type CreateLearnerRequest = Schemas["CreateLearnerRequest"];
export type AskResponse = Schemas["AskResponse"];
export type DemonstrationSummary = Schemas["DemonstrationSummary"];
export type EcvdUploadResponse = Schemas["EcvdUploadResponse"];
export type ErrorBody = Schemas["ErrorBody"];
export type StopAllOut = Schemas["StopAllOut"];
export type Health = Schemas["Health"];

/** A frame of `GET /api/sessions/{id}/events` (server/src/session/events.rs). The WebSocket's
 * frames are not in the OpenAPI document, so their shape is stated here; only the fields the
 * dashboard reads are listed. */
export type SessionEvent =
  | { type: "trial_started"; session: string; n: number; run: string | null }
  | { type: "trial_finished"; session: string; trial: { n: number; reward: number } }
  | { type: "trial_awaiting_reward"; session: string; trial: { n: number } }
  | { type: "trial_failed"; session: string; n: number; error: string }
  | { type: "learner_updated"; session: string; learner: string; observations: number; best_mean: number | null }
  | { type: "run_progress"; session: string; run: string; completed: number; requested: number; state: string;
      awaiting_reward: number | null }
  | { type: "session_state"; session: string; state: string };

/** Names of the six grasp parameters (object frame; m and rad). */
export const GRASP_DIMS = ["x", "y", "z", "rx", "ry", "rz"] as const;
