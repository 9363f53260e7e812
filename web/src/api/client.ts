// Thin typed calls of the REST API. A non-2xx answer becomes an ApiFailure carrying the server's
// `{error, message}` so pages can show the server's own words.
import type {
  AskResponse, CloudOut, CreateLearnerRequest, CreateSessionRequest, DemonstrationSummary,
  EcvdUploadResponse, ErrorBody, GraspUploadOut, Health, LearnerDetail, LearnerSummary, MeritSlice,
  RunOut, SceneDetail, SceneListItem, SessionOut, StopAllOut, TrialDetailOut, TrialOut, TrialPage,
} from "./types";
import { accessToken, askForToken } from "../access";

export class ApiFailure extends Error {
  constructor(public status: number, public code: string, message: string) {
    super(message);
  }
}

async function send(method: string, path: string, body?: BodyInit, contentType?: string): Promise<Response> {
  const headers: Record<string, string> = {};
  if (contentType) headers["content-type"] = contentType;
  const token = accessToken();
  if (token) headers["authorization"] = `Bearer ${token}`;
  try {
    return await fetch(path, { method, body, headers });
  } catch (e) {
    throw new ApiFailure(0, "unreachable", `the server cannot be reached (${String(e)})`);
  }
}

async function call<T>(method: string, path: string, body?: BodyInit, contentType?: string): Promise<T> {
  let res = await send(method, path, body, contentType);
  // A server reachable beyond loopback refuses changes without its token: ask once, retry once.
  if (res.status === 401) {
    const reason = await res.clone().json().then((e: Partial<ErrorBody>) => e.message ?? "", () => "");
    if (await askForToken(reason || "This server needs its access token for changes.")) {
      res = await send(method, path, body, contentType);
    }
  }
  if (res.status === 204) return undefined as T;
  const text = await res.text();
  let parsed: unknown = undefined;
  try {
    parsed = text ? JSON.parse(text) : undefined;
  } catch {
    /* not JSON */
  }
  if (!res.ok) {
    const err = parsed as Partial<ErrorBody> | undefined;
    throw new ApiFailure(res.status, err?.error ?? "http_error", err?.message ?? `${res.status} ${text}`);
  }
  return parsed as T;
}

const json = (v: unknown) => JSON.stringify(v);
const JSON_TYPE = "application/json";
const enc = encodeURIComponent;

export const api = {
  scenes: () => call<SceneListItem[]>("GET", "/api/scenes"),
  scene: (name: string) => call<SceneDetail>("GET", `/api/scenes/${enc(name)}`),
  ecvd: (name: string) => call<CloudOut>("GET", `/api/scenes/${enc(name)}/ecvd`),
  uploadScene: (name: string, toml: string) =>
    call<SceneDetail>("POST", "/api/scenes", json({ name, toml }), JSON_TYPE),
  uploadEcvd: (scene: string, ply: ArrayBuffer) =>
    call<EcvdUploadResponse>("POST", `/api/scenes/${enc(scene)}/ecvd`, ply, "application/octet-stream"),
  uploadDemonstration: (file: File) => {
    const form = new FormData();
    form.append("file", file, file.name);
    return call<DemonstrationSummary>("POST", "/api/demonstrations", form);
  },
  demonstrations: () => call<DemonstrationSummary[]>("GET", "/api/demonstrations"),

  sessions: () => call<SessionOut[]>("GET", "/api/sessions"),
  session: (id: string) => call<SessionOut>("GET", `/api/sessions/${enc(id)}`),
  createSession: (req: CreateSessionRequest) =>
    call<SessionOut>("POST", "/api/sessions", json(req), JSON_TYPE),
  runOne: (id: string) => call<TrialOut>("POST", `/api/sessions/${enc(id)}/trials`),
  startRun: (id: string, trials: number) =>
    call<RunOut>("POST", `/api/sessions/${enc(id)}/runs`, json({ trials }), JSON_TYPE),
  stopRun: (id: string, run: string) =>
    call<RunOut>("POST", `/api/sessions/${enc(id)}/runs/${enc(run)}/stop`),
  stopAll: () => call<StopAllOut>("POST", "/api/runs/stop"),
  trials: (id: string, offset: number, limit: number) =>
    call<TrialPage>("GET", `/api/sessions/${enc(id)}/trials?offset=${offset}&limit=${limit}`),
  trial: (id: string, n: number) => call<TrialDetailOut>("GET", `/api/sessions/${enc(id)}/trials/${n}`),
  enterReward: (id: string, n: number, reward: number) =>
    call<TrialOut>("POST", `/api/sessions/${enc(id)}/trials/${n}/reward`, json({ reward }), JSON_TYPE),
  sessionMerit: (id: string, dims: number[], resolution: number, at?: number[]) =>
    call<MeritSlice>("GET", `/api/sessions/${enc(id)}/merit?${meritQuery(dims, resolution, at)}`),
  uploadGrasps: (id: string, body: string, contentType: string) =>
    call<GraspUploadOut>("POST", `/api/sessions/${enc(id)}/grasps`, body, contentType),

  learners: () => call<LearnerSummary[]>("GET", "/api/learners"),
  learner: (id: string) => call<LearnerDetail>("GET", `/api/learners/${enc(id)}`),
  createLearner: (req: CreateLearnerRequest) =>
    call<LearnerSummary>("POST", "/api/learners", json(req), JSON_TYPE),
  deleteLearner: (id: string) => call<void>("DELETE", `/api/learners/${enc(id)}`),
  ask: (id: string) => call<AskResponse>("POST", `/api/learners/${enc(id)}/ask`, "{}", JSON_TYPE),
  tell: (id: string, x: number[], reward: number) =>
    call<LearnerSummary>("POST", `/api/learners/${enc(id)}/tell`, json({ x, reward }), JSON_TYPE),
  learnerMerit: (id: string, dims: number[], resolution: number, at?: number[]) =>
    call<MeritSlice>("GET", `/api/learners/${enc(id)}/merit?${meritQuery(dims, resolution, at)}`),
  health: () => call<Health>("GET", "/api/health"),
};

function meritQuery(dims: number[], resolution: number, at?: number[]): string {
  const q = new URLSearchParams({ dims: dims.join(","), resolution: String(resolution) });
  if (at) q.set("at", at.join(","));
  return q.toString();
}

/** Every committed trial of a session, in pages of 1000. */
export async function allTrials(id: string, from = 0): Promise<TrialOut[]> {
  const out: TrialOut[] = [];
  for (let offset = from; ; offset += 1000) {
    const page = await api.trials(id, offset, 1000);
    out.push(...page.trials);
    if (offset + page.trials.length >= page.total || page.trials.length === 0) return out;
  }
}

export function errorText(e: unknown): string {
  return e instanceof Error ? e.message : String(e);
}
