// The server's access token (README, "Access"): a server reachable beyond loopback refuses
// changes without it. The page asks for it once, on the first refusal, keeps it for the tab's
// life (sessionStorage) and sends it as a bearer header, or as `access_token` on WebSockets.
import { h } from "./dom";

const KEY = "grasplab-access-token";

export function accessToken(): string | null {
  return sessionStorage.getItem(KEY);
}

/** `?access_token=…` for a WebSocket URL when a token is known, else "". */
export function tokenQuery(): string {
  const t = accessToken();
  return t ? `?access_token=${encodeURIComponent(t)}` : "";
}

let asking: Promise<boolean> | null = null;

/** Asks the user for the token (one dialog however many requests were refused at once);
 * resolves true when one was given. */
export function askForToken(reason: string): Promise<boolean> {
  asking ??= new Promise<boolean>((resolve) => {
    const input = h("input", { type: "password", autocomplete: "off", required: true, "data-testid": "token-input" });
    const dialog = h("dialog", { class: "token-dialog", "aria-labelledby": "token-title", "data-testid": "token-dialog" },
      h("form", { method: "dialog" },
        h("h2", { id: "token-title" }, "Access token"),
        h("p", {}, reason),
        h("p", { class: "hint" }, "The server printed it at start (`grasplab access token: …`), or it is in the file given as --token-file."),
        h("label", {}, "Token ", input),
        h("div", { class: "row" },
          h("button", { type: "submit", value: "ok", "data-testid": "token-submit" }, "Use token"),
          h("button", { type: "submit", value: "cancel", formnovalidate: true }, "Cancel"))));
    dialog.addEventListener("close", () => {
      const given = dialog.returnValue === "ok" && input.value.trim() !== "";
      if (given) sessionStorage.setItem(KEY, input.value.trim());
      dialog.remove();
      asking = null;
      resolve(given);
    });
    document.body.append(dialog);
    dialog.showModal();
  });
  return asking;
}
