// A drop zone around a labelled file input: drop a file on it, or pick one with the keyboard.
// The server's answer goes into the message element, [data-status=accepted|rejected].
import { h } from "../dom";
import { errorText } from "../api/client";

export interface DropZone {
  el: HTMLElement;
  input: HTMLInputElement;
  message: HTMLElement;
}

export function dropZone(opts: {
  testid: string;
  inputTestid: string;
  messageTestid: string;
  label: string;
  accept: string;
  upload: (file: File) => Promise<string>;
}): DropZone {
  const input = h("input", { type: "file", accept: opts.accept, "data-testid": opts.inputTestid, id: `${opts.inputTestid}-input` });
  const message = h("p", { class: "upload-message", "data-testid": opts.messageTestid, role: "status", "aria-live": "polite" });
  const el = h("div", { class: "dropzone", "data-testid": opts.testid },
    h("label", { for: `${opts.inputTestid}-input` }, opts.label), input,
    h("small", { class: "hint" }, `Drop a file here or choose one (${opts.accept}).`), message);
  const send = async (file: File) => {
    message.dataset.status = "pending";
    message.textContent = `Uploading ${file.name}…`;
    try {
      message.textContent = await opts.upload(file);
      message.dataset.status = "accepted";
    } catch (e) {
      message.textContent = errorText(e);
      message.dataset.status = "rejected";
    }
  };
  input.addEventListener("change", () => {
    const f = input.files?.[0];
    if (f) void send(f).finally(() => (input.value = ""));
  });
  el.addEventListener("dragover", (e) => {
    e.preventDefault();
    el.classList.add("over");
  });
  el.addEventListener("dragleave", () => el.classList.remove("over"));
  el.addEventListener("drop", (e) => {
    e.preventDefault();
    el.classList.remove("over");
    const f = e.dataTransfer?.files[0];
    if (f) void send(f);
  });
  return { el, input, message };
}
