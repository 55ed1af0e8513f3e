// Validates a response against shared/openapi.json with ajv (JSON Schema 2020-12, the dialect
// of OpenAPI 3.1): the integration tests call it for every answer of the live server.
//
//   const check = await responseValidator();
//   const { valid, errors } = check({ method: 'GET', route: '/api/v1/presets/{name}',
//                                     status: 200, contentType: 'application/json', body });
//
// `route` is the path template as the document names it; `body` is the parsed JSON, or its
// text, or for other media types anything (only the media type is checked then). A status the
// operation does not list falls back to its `default` (the error envelope); a method the path
// does not take is checked as the 405 envelope. References to /shared/… are resolved to the
// project's shared/ files, as the server serves them.

import { readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import Ajv2020 from 'ajv/dist/2020.js';

const sharedDir = fileURLToPath(new URL('../../shared/', import.meta.url));
const BASE = 'http://rovdepth.invalid';
const DOCUMENT_ID = `${BASE}/api/v1/openapi.json`;

const readJson = (name) => JSON.parse(readFileSync(sharedDir + name, 'utf8'));
const escapePointer = (token) => token.replace(/~/g, '~0').replace(/\//g, '~1');
const mediaType = (value) => (value ?? '').split(';')[0].trim().toLowerCase();
const isJsonType = (type) => type === 'application/json' || type.endsWith('+json');

// The document's entry for `type` among `content` keys ("*/*", "image/*" and parameters allowed).
function contentKeyFor(content, type) {
  const keys = Object.keys(content);
  return keys.find((key) => mediaType(key) === type) ??
         keys.find((key) => mediaType(key) === `${type.split('/')[0]}/*`) ??
         keys.find((key) => mediaType(key) === '*/*');
}

export async function responseValidator() {
  const document = readJson('openapi.json');
  // discriminator: config.schema.json's unions (source, joints) are oneOf + discriminator.
  const ajv = new Ajv2020({ strict: false, allErrors: true, allowUnionTypes: true, discriminator: true });
  // Each shared schema under the URL it has on the server (their own $id would not be found
  // from the document's /shared/… references).
  for (const name of ['status.schema.json', 'config.schema.json', 'layout.schema.json'])
    ajv.addSchema({ ...readJson(name), $id: `${BASE}/shared/${name}` });
  ajv.addSchema({ ...document, $id: DOCUMENT_ID });
  const compiled = new Map();

  const resolveResponse = (response, pointer) => {
    while (response && response.$ref) {
      const name = response.$ref.replace('#/components/responses/', '');
      pointer = `/components/responses/${escapePointer(name)}`;
      response = document.components.responses[name];
    }
    return { response, pointer };
  };

  return function validate({ method, route, status, contentType, body }) {
    const errors = [];
    const verb = method.toLowerCase();
    const operation = document.paths[route]?.[verb];
    let found;
    if (!document.paths[route]) {
      if (status !== 404) return { valid: false, errors: [`no path ${route} in the document`] };
      found = resolveResponse({ $ref: '#/components/responses/NotFound' });
    } else if (!operation) {
      if (status !== 405) return { valid: false, errors: [`${method} ${route} is not in the document`] };
      found = resolveResponse({ $ref: '#/components/responses/MethodNotAllowed' });
    } else {
      const key = [String(status), `${String(status)[0]}XX`, 'default'].find((k) => operation.responses[k]);
      if (!key) return { valid: false, errors: [`${method} ${route} lists no response ${status}`] };
      found = resolveResponse(operation.responses[key],
                              `/paths/${escapePointer(route)}/${verb}/responses/${key}`);
    }
    const { response, pointer } = found;
    const empty = body === undefined || body === null || body === '' ||
                  (body instanceof Uint8Array && body.length === 0);
    if (!response.content) {
      if (!empty) errors.push(`${status} has no body in the document, but one came`);
      return { valid: errors.length === 0, errors };
    }
    if (verb === 'head') return { valid: true, errors };
    const type = mediaType(contentType);
    const key = contentKeyFor(response.content, type);
    if (!key) {
      errors.push(`content type ${contentType} is not one of ${Object.keys(response.content).join(', ')}`);
      return { valid: false, errors };
    }
    const schema = response.content[key].schema;
    if (!schema || !isJsonType(type)) return { valid: true, errors };
    let value = body;
    if (typeof body === 'string' || body instanceof Uint8Array) {
      try {
        value = JSON.parse(typeof body === 'string' ? body : new TextDecoder().decode(body));
      } catch (error) {
        return { valid: false, errors: [`the body is not JSON: ${error.message}`] };
      }
    }
    const schemaPointer = `${pointer}/content/${escapePointer(key)}/schema`;
    let check = compiled.get(schemaPointer);
    if (!check) {
      check = ajv.compile({ $ref: `${DOCUMENT_ID}#${schemaPointer}` });
      compiled.set(schemaPointer, check);
    }
    if (!check(value))
      for (const error of check.errors) errors.push(`${error.instancePath || '/'} ${error.message}`);
    return { valid: errors.length === 0, errors };
  };
}
