// The view in the URL's fragment, so a link reproduces it: `#s=<scenario>&mode=solve&view=3d`,
// where the scenario is its minified JSON, deflated (CompressionStream "deflate-raw") and
// base64url-encoded. The fragment never reaches the server.

async function pipe(bytes, stream) {
  const out = new Blob([bytes]).stream().pipeThrough(stream);
  return new Uint8Array(await new Response(out).arrayBuffer());
}

function toBase64Url(bytes) {
  let binary = "";
  for (const b of bytes) binary += String.fromCharCode(b);
  return btoa(binary).replace(/\+/g, "-").replace(/\//g, "_").replace(/=+$/, "");
}

function fromBase64Url(text) {
  const binary = atob(text.replace(/-/g, "+").replace(/_/g, "/"));
  return Uint8Array.from(binary, (c) => c.charCodeAt(0));
}

/** The fragment for `state` = `{ scenarioText, mode, view }` (the scenario minified). */
export async function encodeState({ scenarioText, mode, view }) {
  let minified = scenarioText;
  try {
    minified = JSON.stringify(JSON.parse(scenarioText));
  } catch {
    // Shared as typed, errors and all.
  }
  const packed = await pipe(new TextEncoder().encode(minified), new CompressionStream("deflate-raw"));
  const params = new URLSearchParams({ s: toBase64Url(packed), mode, view });
  return `#${params}`;
}

/** The state of a fragment made by `encodeState`, or null if it holds none. */
export async function decodeState(hash) {
  const params = new URLSearchParams(hash.replace(/^#/, ""));
  const packed = params.get("s");
  if (!packed) return null;
  const bytes = await pipe(fromBase64Url(packed), new DecompressionStream("deflate-raw"));
  const text = new TextDecoder().decode(bytes);
  let scenarioText = text;
  try {
    scenarioText = JSON.stringify(JSON.parse(text), null, 2);
  } catch {
    // Shared with an error in it: shown as it was, and the engine names the error.
  }
  return { scenarioText, mode: params.get("mode") ?? "reach", view: params.get("view") ?? "plane" };
}
