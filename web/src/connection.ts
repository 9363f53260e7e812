// The page's link to the server, shown by [data-testid=connection][data-state=live|reconnecting].
// On a session view it is that session's event WebSocket; elsewhere a health poll. Either way,
// when the link comes back after a loss (e.g. a server restart) the page's `resync` runs so the
// data are re-read from the server instead of trusted from before.
import { api } from "./api/client";
import type { SessionEvent } from "./api/types";
import { accessToken, askForToken, tokenQuery } from "./access";

export type ConnectionState = "live" | "reconnecting";

const RETRY_MIN_MS = 300;
const RETRY_MAX_MS = 3000;
const POLL_MS = 2000;

export class Connection {
  private socket: WebSocket | null = null;
  private timer: number | undefined;
  private retry = RETRY_MIN_MS;
  private closed = false;
  private everLive = false;
  private state: ConnectionState = "reconnecting";

  constructor(
    private indicator: HTMLElement,
    private session: string | null,
    private onEvent: (e: SessionEvent) => void,
    private resync: () => void,
  ) {
    this.show("reconnecting");
    if (session) this.open();
    else this.poll();
  }

  /** Stops watching (the page is left). */
  close(): void {
    this.closed = true;
    window.clearTimeout(this.timer);
    this.socket?.close();
  }

  private show(state: ConnectionState): void {
    this.state = state;
    this.indicator.dataset.state = state;
    this.indicator.textContent = state === "live" ? "● live" : "○ reconnecting…";
    this.indicator.title = state === "live" ? "Connected to the server" : "Lost the server; retrying";
  }

  private wentLive(): void {
    const wasLive = this.state === "live";
    this.show("live");
    this.retry = RETRY_MIN_MS;
    // The first connection follows the page's own first read; later ones re-read.
    if (this.everLive && !wasLive) this.resync();
    this.everLive = true;
  }

  private lost(): void {
    this.show("reconnecting");
    this.everLive = true;
  }

  private open(): void {
    if (this.closed) return;
    const scheme = location.protocol === "https:" ? "wss" : "ws";
    const ws = new WebSocket(`${scheme}://${location.host}/api/sessions/${encodeURIComponent(this.session!)}/events${tokenQuery()}`);
    this.socket = ws;
    let opened = false;
    ws.onopen = () => {
      opened = true;
      this.wentLive();
    };
    ws.onmessage = (m) => {
      try {
        this.onEvent(JSON.parse(String(m.data)) as SessionEvent);
      } catch {
        /* a frame that is not an event is ignored */
      }
    };
    ws.onclose = () => {
      if (this.closed) return;
      this.lost();
      if (!opened && !accessToken()) void this.askIfTokenNeeded();
      this.timer = window.setTimeout(() => this.open(), this.retry);
      this.retry = Math.min(this.retry * 2, RETRY_MAX_MS);
    };
  }

  /** A refused upgrade looks like any lost connection; the health answer tells whether the
   * server wants its token, and then the user is asked for it. */
  private async askIfTokenNeeded(): Promise<void> {
    const health = await api.health().catch(() => null);
    if (health?.token_required && !accessToken()) {
      await askForToken("Watching a session's live events needs this server's access token.");
    }
  }

  private poll(): void {
    if (this.closed) return;
    api.health().then(
      () => this.wentLive(),
      () => this.lost(),
    ).finally(() => {
      if (!this.closed) this.timer = window.setTimeout(() => this.poll(), this.state === "live" ? POLL_MS : RETRY_MIN_MS * 2);
    });
  }
}
