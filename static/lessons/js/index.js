// The lesson list, with each lesson's summary and your progress: done (each
// exercise solved once), tried, or not started.
import { LESSONS, lessonUrl } from "./catalog.js";
import { carriedQuery, getStr } from "./state.js";
import { lessonStatus, loadProgress, PROGRESS_KEY } from "./exercise.js";

if (getStr("mode", "") === "projector") {
  document.documentElement.classList.add("projector");
  document.body.classList.add("projector");
}
const list = document.getElementById("lesson-list");

function render() {
  const progress = loadProgress();
  list.replaceChildren();
  for (const l of LESSONS) {
    const status = lessonStatus(progress, l.slug, l.exercises);
    const li = document.createElement("li");
    li.dataset.status = status;
    li.innerHTML = `<a href="${lessonUrl(l, carriedQuery())}">${l.title}</a>
      <span class="status-badge ${status.replace(" ", "-")}">${status === "done" ? "✓ done" : status}</span>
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
