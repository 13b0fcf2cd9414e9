// The lesson list, with each lesson's summary and the exercises you solved.
import { LESSONS, lessonUrl } from "./catalog.js";
import { carriedQuery, getStr } from "./state.js";
import { loadProgress, PROGRESS_KEY } from "./exercise.js";

if (getStr("mode", "") === "projector") {
  document.documentElement.classList.add("projector");
  document.body.classList.add("projector");
}
const list = document.getElementById("lesson-list");

function render() {
  const progress = loadProgress();
  list.replaceChildren();
  for (const l of LESSONS) {
    const solved = Object.values(progress[l.slug] || {}).filter((p) => p.solved > 0).length;
    const li = document.createElement("li");
    li.innerHTML = `<a href="${lessonUrl(l, carriedQuery())}">${l.title}</a>
      ${solved ? `<span class="done" title="exercises solved">✓ ${solved}</span>` : ""}
      <br><span class="summary"></span>`;
    li.querySelector(".summary").textContent = l.summary;
    list.appendChild(li);
  }
}
render();

document.getElementById("forget").addEventListener("click", () => {
  localStorage.removeItem(PROGRESS_KEY);
  render();
});

// PageDown (a clicker) starts the first lesson.
document.addEventListener("keydown", (ev) => {
  if (ev.key === "PageDown") {
    ev.preventDefault();
    location.assign(lessonUrl(LESSONS[0], carriedQuery()));
  }
});
