// The shop's API page: Swagger UI on this server's /openapi.json, nothing fetched elsewhere
// (no validator badge, no remote spec). Loaded by /docs after swagger-ui-bundle.js.
"use strict";
window.addEventListener("load", () => {
  window.ui = SwaggerUIBundle({
    url: "/openapi.json",
    dom_id: "#swagger-ui",
    deepLinking: true,
    validatorUrl: null,
    tryItOutEnabled: false,
    persistAuthorization: false,
  });
});
