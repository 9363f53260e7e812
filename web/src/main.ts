// The dashboard's entry: the page frame (navigation, connection state) and the hash router.
import "./style.css";
import { Connection } from "./connection";
import { fill, h } from "./dom";
import { parseRoute, type Page } from "./router";
import { sessionsPage } from "./pages/sessions";
import { sessionPage } from "./pages/session";
import { uploadsPage } from "./pages/uploads";
import { learnersPage } from "./pages/learners";

const indicator = h("span", { class: "connection", "data-testid": "connection", "data-state": "reconnecting", role: "status", "aria-live": "polite" });
const nav = h("nav", { "aria-label": "Main" },
  h("a", { href: "#/sessions", "data-nav": "sessions" }, "Sessions"),
  h("a", { href: "#/uploads", "data-nav": "uploads" }, "Uploads"),
  h("a", { href: "#/learners", "data-nav": "learners" }, "Learners"));
const main = h("main", { id: "main", tabindex: -1 });
document.body.append(
  h("a", { href: "#main", class: "skip", onclick: (e: Event) => { e.preventDefault(); main.focus(); } }, "Skip to content"),
  h("header", { class: "top" }, h("a", { href: "#/", class: "brand" }, "GraspLab"), nav, indicator),
  main);

let page: Page | null = null;
let connection: Connection | null = null;

function route(): void {
  page?.leave();
  connection?.close();
  const r = parseRoute(location.hash);
  for (const a of nav.querySelectorAll("a")) {
    const current = r && (a.dataset.nav === r.name || (r.name === "session" && a.dataset.nav === "sessions"));
    if (current) a.setAttribute("aria-current", "page");
    else a.removeAttribute("aria-current");
  }
  if (!r) {
    fill(main, h("h1", {}, "Not found"), h("p", {}, "No such page. ", h("a", { href: "#/sessions" }, "Go to the sessions.")));
    page = { session: null, resync: () => {}, leave: () => {} };
  } else if (r.name === "sessions") page = sessionsPage(main);
  else if (r.name === "session") page = sessionPage(main, r.id);
  else if (r.name === "uploads") page = uploadsPage(main);
  else page = learnersPage(main);
  const current = page;
  connection = new Connection(indicator, current.session, (e) => current.onEvent?.(e), () => current.resync());
}

window.addEventListener("hashchange", route);
route();
