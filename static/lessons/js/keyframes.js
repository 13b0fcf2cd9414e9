// Two keyframe rotations, each an axis (a preset) and an angle, bound to
// the URL. Shared by the slerp and lerp lessons.
import { slider, select } from "./controls.js";
import { results } from "./api.js";

export const AXES = { x: [1, 0, 0], y: [0, 1, 0], z: [0, 0, 1], xy: [1, 1, 0], xyz: [1, 1, 1] };

export const AXIS_OPTIONS = Object.keys(AXES).map((k) => `<option value="${k}">${k === "xy" ? "[1,1,0]" : k === "xyz" ? "[1,1,1]" : k}</option>`).join("");

/** Wire <select id="{p}0-axis">, <input id="{p}0-deg"> (and 1); returns
 *  an async function giving [q0, q1] from the server. */
export function keyframes(onChange, defaults = {}, hostId = "keyframes") {
  const d = { ax0: "x", deg0: 30, ax1: "xyz", deg1: 150, ...defaults };
  document.getElementById(hostId).innerHTML = KEYFRAME_HTML
    .replace("@ax0", d.ax0).replace("@deg0", d.deg0).replace("@ax1", d.ax1).replace("@deg1", d.deg1);
  for (const sel of document.querySelectorAll("select.axis-preset")) {
    const v = sel.dataset.default;
    sel.innerHTML = AXIS_OPTIONS;
    sel.value = v;
  }
  const a0 = select("k0-axis", onChange);
  const a1 = select("k1-axis", onChange);
  const d0 = slider("k0-deg", onChange, 0);
  const d1 = slider("k1-deg", onChange, 0);
  return async () => {
    const [q0, q1] = await results([
      ["quat.from_axis_angle", { axis: AXES[a0()], angle_deg: d0() }],
      ["quat.from_axis_angle", { axis: AXES[a1()], angle_deg: d1() }],
    ]);
    return [q0, q1];
  };
}

const KEYFRAME_HTML = `
  <div class="row">
    <label>q₀ about <select id="k0-axis" data-key="ax0" class="axis-preset" data-default="@ax0"></select></label>
    <span class="ctl"><label for="k0-deg">by</label><input type="range" id="k0-deg" data-key="deg0" min="-180" max="180" step="1" value="@deg0"><output for="k0-deg"></output>°</span>
  </div>
  <div class="row">
    <label>q₁ about <select id="k1-axis" data-key="ax1" class="axis-preset" data-default="@ax1"></select></label>
    <span class="ctl"><label for="k1-deg">by</label><input type="range" id="k1-deg" data-key="deg1" min="-180" max="180" step="1" value="@deg1"><output for="k1-deg"></output>°</span>
  </div>`;
