// Starts Swagger UI on /docs from the vendored bundle (no CDN, no inline script).
window.SwaggerUIBundle({
  url: document.getElementById("swagger-ui").dataset.openapiUrl,
  dom_id: "#swagger-ui",
  // No deep links: Swagger UI renders them as a link inside each operation's
  // summary button (nested interactive controls, which screen readers cannot reach).
  deepLinking: false,
  tryItOutEnabled: true,
});

// Swagger UI's request-body textarea has no label: name it for screen readers
// (it is drawn when an operation opens, so watch for it).
const host = document.getElementById("swagger-ui");
new MutationObserver(() => {
  for (const t of host.querySelectorAll("textarea:not([aria-label])")) t.setAttribute("aria-label", "request body (JSON)");
}).observe(host, { childList: true, subtree: true });
