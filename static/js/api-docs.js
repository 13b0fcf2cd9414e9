// Starts Swagger UI on /docs from the vendored bundle (no CDN, no inline script).
window.SwaggerUIBundle({
  url: document.getElementById("swagger-ui").dataset.openapiUrl,
  dom_id: "#swagger-ui",
  deepLinking: true,
  tryItOutEnabled: true,
});
