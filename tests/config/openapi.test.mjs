// shared/openapi.json: the document itself is valid OpenAPI 3.1 (swagger-parser, with its
// /shared/… references resolved to the project's shared/ files as the server serves them), it
// names every route of the server's table, and tests/integration/openapi_check.mjs (which the
// integration tests use on live answers) accepts and refuses hand-made responses as it should.
// Run by CTest as config/openapi; needs tests/node_modules (npm ci in tests/).

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { basename } from 'node:path';
import { fileURLToPath } from 'node:url';
import SwaggerParser from '@apidevtools/swagger-parser';
// swagger-parser's own dependency (in package-lock.json): it dereferences the shared schemas.
import $RefParser from '@apidevtools/json-schema-ref-parser';
import { responseValidator } from '../integration/openapi_check.mjs';

const sourceDir = fileURLToPath(new URL('../../', import.meta.url));
const sharedDir = `${sourceDir}shared/`;
const documentFile = `${sharedDir}openapi.json`;
const document = JSON.parse(readFileSync(documentFile, 'utf8'));
const readJson = (file) => JSON.parse(readFileSync(file, 'utf8'));

// "/shared/x.json" (what a client of the server resolves against its address) → shared/x.json.
const sharedResolver = {
  order: 1,
  canRead: (file) => /\/shared\/[^/]+\.json$/.test(file.url),
  read: (file) => readFileSync(sharedDir + basename(file.url)),
};

// The document with each {"$ref": "/shared/x.json"} replaced by that schema, dereferenced on
// its own. (swagger-parser 12 loses the base of "#/$defs/…" references inside a referenced
// file whose root it inlines; json-schema-ref-parser alone resolves them right.)
async function withSharedSchemasInline(doc) {
  const inline = {};
  for (const name of ['status.schema.json', 'config.schema.json', 'layout.schema.json'])
    inline[`/shared/${name}`] = await $RefParser.dereference(`${sharedDir}${name}`, readJson(`${sharedDir}${name}`),
                                                               { resolve: { http: false } });
  let replaced = 0;
  const walk = (node) => {
    if (!node || typeof node !== 'object') return node;
    if (typeof node.$ref === 'string' && inline[node.$ref]) {
      const { $ref, ...siblings } = node;
      replaced += 1;
      return { ...structuredClone(inline[$ref]), ...siblings };
    }
    for (const key of Object.keys(node)) node[key] = walk(node[key]);
    return node;
  };
  const out = walk(structuredClone(doc));
  assert.ok(replaced >= 3, 'the document refers to the shared schemas');
  return out;
}

test('shared/openapi.json is a valid OpenAPI 3.1 document', async () => {
  assert.equal(document.openapi, '3.1.0');
  // The document as it is, parsed with its references resolved (the files exist) ...
  await SwaggerParser.resolve(documentFile, { resolve: { shared: sharedResolver, http: false } });
  // ... and validated whole, the shared schemas in place.
  const api = await SwaggerParser.validate(await withSharedSchemasInline(document), {
    resolve: { http: false, file: false },
  });
  assert.ok(api.paths['/api/v1/params']);
  // The references were followed: the status schema is inside the dereferenced document.
  const status = api.paths['/api/v1/status'].get.responses['200'].content['application/json'].schema;
  assert.ok(status.required.includes('frame'));
});

test('a broken document is refused (the validation can fail)', async () => {
  const broken = structuredClone(document);
  broken.paths['/api/v1/params'].patch.responses['200'].content['application/json'].schema = {
    $ref: '#/components/schemas/NoSuchSchema',
  };
  await assert.rejects(SwaggerParser.validate(await withSharedSchemasInline(broken), {
    resolve: { http: false, file: false } }), /NoSuchSchema/);
  const badParameter = structuredClone(document);
  badParameter.paths['/api/v1/presets'].get.parameters = [{ name: 'x', in: 'body' }];
  await assert.rejects(SwaggerParser.validate(await withSharedSchemasInline(badParameter), {
    resolve: { http: false, file: false } }));
  const missingFile = structuredClone(document);
  missingFile.components.schemas.Status.$ref = '/shared/no-such.schema.json';
  await assert.rejects(SwaggerParser.resolve(missingFile, { resolve: { shared: sharedResolver, http: false } }));
});

test('every route of the server table is described', () => {
  const table = readFileSync(`${sourceDir}server/net/request_route.cpp`, 'utf8');
  const exact = [...table.matchAll(/\.path = "([^"]+)",\s*\.match = Match::kExact/g)].map((m) => m[1]);
  assert.ok(exact.length >= 10, `found only ${exact.length} routes in request_route.cpp`);
  for (const path of exact) assert.ok(document.paths[path], `${path} is not in the document`);
  for (const path of ['/api/v1/presets/{name}', '/api/v1/presets/{name}/apply', '/shared/{file}', '/',
                      '/api/v1/layouts/{name}',
                      // The actions of the calibration's {action} route.
                      '/api/v1/calibration/capture', '/api/v1/calibration/auto', '/api/v1/calibration/run',
                      '/api/v1/calibration/drop', '/api/v1/calibration/apply', '/api/v1/calibration/save',
                      '/api/v1/calibration/reset', '/api/v1/calibration/board',
                      // Answered by the point-cloud and video work of the same issue.
                      '/ws/v1/telemetry', '/ws/v1/cloud', '/api/v1/snapshot/cloud.ply',
                      '/stream/overlay.mjpg', '/stream/left.mjpg', '/stream/right.mjpg',
                      '/stream/distance.mjpg'])
    assert.ok(document.paths[path], `${path} is not in the document`);
  const stream = document.paths['/stream/overlay.mjpg'].get;
  const names = stream.parameters.map((p) => document.components.parameters[p.$ref.split('/').pop()].name);
  assert.deepEqual(names.sort(), ['fps', 'quality', 'width']);
  assert.equal(document.paths['/ws/v1/cloud'].get.responses['101'].description.startsWith('Switching'), true);
  assert.match(document.paths['/ws/v1/cloud'].get.description, /shared\/cloud\.md/);
});

test('writes need a credential; every operation has the error envelope as default', () => {
  for (const [path, item] of Object.entries(document.paths)) {
    for (const [method, operation] of Object.entries(item)) {
      assert.ok(operation.responses.default, `${method} ${path} has no default`);
      const writes = ['patch', 'put', 'delete', 'post'].includes(method) && path !== '/api/v1/session';
      if (writes) {
        assert.ok(operation.security.every((s) => Object.keys(s).length > 0),
                  `${method} ${path} may be used without credentials`);
        for (const code of ['401', '403']) assert.ok(operation.responses[code], `${method} ${path}: no ${code}`);
      }
      if (operation.requestBody) {
        for (const code of ['400', '413', '415'])
          assert.ok(operation.responses[code], `${method} ${path} takes a body but lists no ${code}`);
      }
    }
  }
});

test('responseValidator accepts documented answers and refuses others', async () => {
  const check = await responseValidator();
  const ok = (response) => {
    const result = check(response);
    assert.ok(result.valid, `${response.method} ${response.route} ${response.status}: ${result.errors.join('; ')}`);
  };
  const bad = (response, pattern) => {
    const result = check(response);
    assert.equal(result.valid, false, `${response.method} ${response.route} ${response.status} passed`);
    if (pattern) assert.match(result.errors.join('; '), pattern);
  };
  const json = 'application/json';
  const status = readJson(`${sharedDir}status.example.json`);
  ok({ method: 'GET', route: '/api/v1/status', status: 200, contentType: json, body: status });
  ok({ method: 'GET', route: '/api/v1/status', status: 200, contentType: 'application/json; charset=utf-8',
       body: JSON.stringify(status) });
  bad({ method: 'GET', route: '/api/v1/status', status: 200, contentType: json, body: {} }, /required/);
  bad({ method: 'GET', route: '/api/v1/status', status: 200, contentType: 'text/html', body: '<p>' }, /content type/);
  bad({ method: 'GET', route: '/api/v1/status', status: 200, contentType: json, body: '{"a":' }, /not JSON/);

  const config = readJson(`${sourceDir}config/synthetic-dive.json`);
  ok({ method: 'GET', route: '/api/v1/params', status: 200, contentType: json, body: config });
  bad({ method: 'GET', route: '/api/v1/params', status: 200, contentType: json, body: { ...config, colour: 1 } });
  bad({ method: 'GET', route: '/api/v1/params', status: 200, contentType: json,
        body: { ...config, joints: { type: 'can' } } }, /discriminator|oneOf/);
  ok({ method: 'PATCH', route: '/api/v1/params', status: 200, contentType: json,
       body: { params: config, applies_from_frame: 12, changed: ['/overlay/max_distance_mm'], restart_required: [] } });
  bad({ method: 'PATCH', route: '/api/v1/params', status: 200, contentType: json,
        body: { params: config, changed: [] } }, /applies_from_frame/);

  const envelope = (code, status, extra = {}) => ({ error: { status, code, message: 'why', ...extra } });
  ok({ method: 'PATCH', route: '/api/v1/params', status: 422, contentType: json,
       body: envelope('invalid_parameters', 422, { problems: [{ path: '/overlay/alpha', value: 7, expected: '0 .. 1' }] }) });
  bad({ method: 'PATCH', route: '/api/v1/params', status: 422, contentType: json,
        body: { error: { status: 422, code: 'invalid_parameters' } } }, /message/);
  ok({ method: 'PATCH', route: '/api/v1/params', status: 400, contentType: json,
       body: envelope('bad_json', 400, { at_byte: 26 }) });
  ok({ method: 'POST', route: '/api/v1/status', status: 405, contentType: json, body: envelope('method_not_allowed', 405) });
  bad({ method: 'POST', route: '/api/v1/status', status: 200, contentType: json, body: {} }, /not in the document/);
  ok({ method: 'GET', route: '/api/v1/nothing', status: 404, contentType: json, body: envelope('not_found', 404) });
  // An undocumented status is checked as the envelope (default).
  ok({ method: 'GET', route: '/api/v1/params', status: 414, contentType: json, body: envelope('uri_too_long', 414) });
  bad({ method: 'GET', route: '/api/v1/params', status: 414, contentType: json, body: { oops: true } });

  ok({ method: 'POST', route: '/api/v1/session', status: 200, contentType: json, body: { role: 'pilot', expires_in_s: 43200 } });
  bad({ method: 'POST', route: '/api/v1/session', status: 200, contentType: json, body: { role: 'admin', expires_in_s: 1 } });
  ok({ method: 'DELETE', route: '/api/v1/session', status: 204, contentType: undefined, body: '' });
  ok({ method: 'GET', route: '/api/v1/session', status: 200, contentType: json,
       body: { role: 'observer', via: 'cookie', open_reads: false, can_write: false } });
  ok({ method: 'GET', route: '/api/v1/session', status: 200, contentType: json,
       body: { role: null, via: null, open_reads: true, can_write: false } });
  bad({ method: 'GET', route: '/api/v1/session', status: 200, contentType: json,
        body: { role: 'pilot', via: 'url', open_reads: true, can_write: true } });
  bad({ method: 'GET', route: '/api/v1/session', status: 200, contentType: json,
        body: { role: 'pilot', via: 'bearer', open_reads: true } }, /can_write/);
  bad({ method: 'DELETE', route: '/api/v1/presets/{name}', status: 204, contentType: json, body: '{}' }, /no body/);
  ok({ method: 'PUT', route: '/api/v1/presets/{name}', status: 201, contentType: json,
       body: { name: 'turbid', patch: { overlay: { max_distance_mm: 800 } } } });
  bad({ method: 'GET', route: '/api/v1/presets/{name}', status: 200, contentType: json,
        body: { name: 'bad name', patch: {} } }, /pattern/);
  ok({ method: 'GET', route: '/api/v1/snapshot/overlay.jpg', status: 200, contentType: 'image/jpeg',
       body: new Uint8Array([0xff, 0xd8]) });
  bad({ method: 'GET', route: '/api/v1/snapshot/overlay.jpg', status: 200, contentType: 'image/png',
        body: new Uint8Array([0x89]) }, /content type/);
  ok({ method: 'HEAD', route: '/api/v1/params', status: 200, contentType: json, body: '' });

  const layout = { version: 1, dock: { grid: {}, panels: {} } };
  ok({ method: 'GET', route: '/api/v1/layouts/{name}', status: 200, contentType: json, body: layout });
  bad({ method: 'GET', route: '/api/v1/layouts/{name}', status: 200, contentType: json,
        body: { version: 2, dock: {} } });
  bad({ method: 'GET', route: '/api/v1/layouts/{name}', status: 200, contentType: json,
        body: { version: 1, dock: [] } });
  ok({ method: 'PUT', route: '/api/v1/layouts/{name}', status: 201, contentType: json,
       body: { name: 'dive-1', saved_unix_s: 1797500000 } });
  bad({ method: 'PUT', route: '/api/v1/layouts/{name}', status: 201, contentType: json,
        body: { name: 'dive 1', saved_unix_s: 1797500000 } }, /pattern/);
  ok({ method: 'PUT', route: '/api/v1/layouts/{name}', status: 409, contentType: json,
       body: envelope('too_many_layouts', 409) });
  ok({ method: 'GET', route: '/api/v1/layouts', status: 200, contentType: json,
       body: { layouts: [{ name: 'a', saved_unix_s: 1 }] } });
  bad({ method: 'GET', route: '/api/v1/layouts', status: 200, contentType: json, body: { layouts: [{ name: 'a' }] } });
  ok({ method: 'DELETE', route: '/api/v1/layouts/{name}', status: 204, contentType: undefined, body: '' });
});
