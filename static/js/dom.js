// The pages' one way to build an element and to hand the reader a file.
//
//   import { el, downloadBlob } from "/js/dom.js";
//   el("button", { type: "button", class: "btn", "data-anim": "n" }, "New ", el("kbd", {}, "n"));
//   downloadBlob(blob, "quatlab-view.png");

/** A new `tag` element with these attributes (name -> value) and children (nodes or text). */
export function el(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [name, value] of Object.entries(attrs)) node.setAttribute(name, value);
  node.append(...children);
  return node;
}

/** Save `blob` as a file called `name` (the browser's download). */
export function downloadBlob(blob, name) {
  const url = URL.createObjectURL(blob);
  const a = el("a", { href: url, download: name });
  document.body.append(a);
  a.click();
  a.remove();
  // The download has started by then; the URL would otherwise hold the blob until the page closes.
  setTimeout(() => URL.revokeObjectURL(url), 10000);
}
