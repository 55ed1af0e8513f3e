// The parameter widgets' decisions without a browser (web/lib/widgets.js): schema → widgets,
// entry → merge patch, the server's 422 problems → per-widget messages, "save current as",
// and one PATCH in flight per slider. The schema fragments below have the form
// server/config/parameter_registry.cpp's ParamsSchema() gives (refs inlined, x-effect, x-unit,
// readOnly); the browser test checks the window against the real server's schema.
import assert from 'node:assert/strict';
import test from 'node:test';

const {
  Kind,
  GROUPS,
  activeMatcher,
  displayValue,
  effectiveDocument,
  effectNote,
  groupOf,
  labelOf,
  LatestValueSender,
  leafPointers,
  matcherOf,
  mergePatchFor,
  parseEntry,
  pointerFromSegments,
  pointerSegments,
  presetList,
  presetNameProblem,
  presetSummary,
  presetPatchFromParams,
  rangeText,
  refusalMessages,
  roundToStep,
  stepFor,
  valueAt,
  widgetsFromSchema,
  widgetsOfGroup,
} = await import(new URL('../../web/lib/widgets.js', import.meta.url));

const schema = {
  $schema: 'https://json-schema.org/draft/2020-12/schema',
  type: 'object',
  properties: {
    name: {type: 'string', minLength: 1, readOnly: true},
    arm: {type: ['string', 'object'], readOnly: true},
    source: {
      type: 'object',
      properties: {
        fps: {type: 'number', exclusiveMinimum: 0, maximum: 120, 'x-effect': 'live', 'x-unit': 'Hz',
              description: 'Frame rate of the synthetic dive [frames/s, Hz].'},
        noise_sigma_dn: {type: 'number', minimum: 0, maximum: 64, 'x-effect': 'live', 'x-unit': 'DN'},
        marine_snow: {type: 'boolean', 'x-effect': 'live'},
        seed: {type: 'integer', minimum: 0, maximum: 4294967295, readOnly: true},
      },
    },
    rig: {
      type: 'object',
      properties: {
        image_width_px: {type: 'integer', minimum: 16, maximum: 16384, 'x-effect': 'restart', 'x-unit': 'px'},
        left: {type: 'object', readOnly: true, properties: {fx_px: {type: 'number'}}},
      },
    },
    matcher: {
      type: 'object',
      properties: {
        type: {enum: ['sgbm', 'elas'], 'x-effect': 'rebuild'},
        sgbm: {
          type: 'object',
          properties: {
            block_size: {type: 'integer', minimum: 1, maximum: 31, 'x-effect': 'rebuild', 'x-unit': 'px'},
          },
        },
        elas: {
          type: 'object',
          properties: {
            preset: {enum: ['robotics', 'middlebury'], 'x-effect': 'rebuild'},
            speckle_size: {type: 'integer', minimum: 0, maximum: 100000000, 'x-effect': 'rebuild', 'x-unit': 'px'},
            beta: {type: 'number', minimum: 1e-6, maximum: 10, 'x-effect': 'rebuild'},
          },
        },
      },
    },
    overlay: {
      type: 'object',
      properties: {
        min_distance_mm: {type: 'number', minimum: 0, exclusiveMaximum: 100000, 'x-effect': 'live', 'x-unit': 'mm'},
        alpha: {type: 'number', minimum: 0, maximum: 1, 'x-effect': 'live'},
        colormap: {enum: ['rainbow', 'colour-blind-safe'], 'x-effect': 'live'},
      },
    },
    staleness: {
      type: 'object',
      properties: {stereo_limit_ms: {type: 'number', minimum: 10, maximum: 60000, 'x-effect': 'live', 'x-unit': 'ms'}},
    },
    nearest_surface: {
      type: 'object',
      properties: {alarm_distance_mm: {type: 'number', minimum: 0, maximum: 5000, 'x-effect': 'live', 'x-unit': 'mm'}},
    },
    streams: {
      type: 'object',
      properties: {
        overlay: {
          type: 'object',
          properties: {jpeg_quality: {type: 'integer', minimum: 1, maximum: 100, 'x-effect': 'live'}},
        },
      },
    },
    server: {
      type: 'object',
      properties: {
        bind: {type: 'string', minLength: 1, 'x-effect': 'restart'},
        port: {type: 'integer', minimum: 0, maximum: 65535, 'x-effect': 'restart'},
      },
    },
  },
};

const params = {
  name: 'synthetic dive',
  arm: {name: 'CoMAS arm', dh: [{a_mm: 0, alpha_deg: 90, d_mm: 229, theta_offset_deg: 0}, {a_mm: 450}]},
  source: {fps: 12, noise_sigma_dn: 2, marine_snow: true, seed: 1},
  rig: {image_width_px: 1280, left: {fx_px: 700}},
  matcher: {type: 'elas', sgbm: {block_size: 5}, elas: {preset: 'robotics', speckle_size: 200, beta: 0.02}},
  overlay: {min_distance_mm: 100, alpha: 0.55, colormap: 'rainbow'},
  staleness: {stereo_limit_ms: 1000},
  nearest_surface: {alarm_distance_mm: 50},
  streams: {overlay: {jpeg_quality: 80}},
  server: {bind: '0.0.0.0', port: 8080},
};

function widgets() {
  const result = widgetsFromSchema(schema);
  assert.equal(result.ok, true, result.error);
  return result.widgets;
}
const byPointer = (pointer) => widgets().find((w) => w.pointer === pointer);

test('every x-effect property becomes a widget, in document order, and readOnly ones are listed', () => {
  const list = widgets();
  assert.deepEqual(list.map((w) => w.pointer), [
    '/name', '/arm', '/source/fps', '/source/noise_sigma_dn', '/source/marine_snow', '/source/seed',
    '/rig/image_width_px', '/rig/left', '/matcher/type', '/matcher/sgbm/block_size',
    '/matcher/elas/preset', '/matcher/elas/speckle_size', '/matcher/elas/beta',
    '/overlay/min_distance_mm', '/overlay/alpha', '/overlay/colormap', '/staleness/stereo_limit_ms',
    '/nearest_surface/alarm_distance_mm', '/streams/overlay/jpeg_quality', '/server/bind', '/server/port',
  ]);
  const readOnly = list.filter((w) => w.readOnly).map((w) => w.pointer);
  assert.deepEqual(readOnly, ['/name', '/arm', '/source/seed', '/rig/left']);
  for (const w of list.filter((w) => w.readOnly)) {
    assert.equal(w.kind, Kind.READ_ONLY);
    assert.equal(w.effect, null);
  }
});

test('the kind follows the type and the bounds', () => {
  assert.equal(byPointer('/overlay/alpha').kind, Kind.SLIDER);
  assert.equal(byPointer('/source/fps').kind, Kind.SLIDER);
  assert.equal(byPointer('/matcher/sgbm/block_size').kind, Kind.SLIDER);
  // 10⁸ integer positions: a slider would jump thousands per pixel.
  assert.equal(byPointer('/matcher/elas/speckle_size').kind, Kind.NUMBER);
  assert.equal(byPointer('/server/port').kind, Kind.NUMBER);
  assert.equal(byPointer('/source/marine_snow').kind, Kind.TOGGLE);
  assert.equal(byPointer('/overlay/colormap').kind, Kind.SELECT);
  assert.deepEqual(byPointer('/overlay/colormap').options, ['rainbow', 'colour-blind-safe']);
  assert.equal(byPointer('/matcher/type').kind, Kind.SELECT);
  assert.equal(byPointer('/server/bind').kind, Kind.TEXT);
});

test('ranges, units, steps and the slider ends respect excluded bounds', () => {
  const alpha = byPointer('/overlay/alpha');
  assert.deepEqual([alpha.min, alpha.max], [{value: 0, exclusive: false}, {value: 1, exclusive: false}]);
  assert.equal(alpha.step, 0.001);
  assert.deepEqual([alpha.sliderMin, alpha.sliderMax], [0, 1]);
  assert.equal(rangeText(alpha), '0 … 1');
  const fps = byPointer('/source/fps');
  assert.equal(fps.unit, 'Hz');
  assert.deepEqual(fps.min, {value: 0, exclusive: true});
  assert.equal(fps.step, 0.1);
  assert.equal(fps.sliderMin, 0.1, 'fps 0 is refused, so the slider starts one step above');
  assert.equal(rangeText(fps), 'more than 0, at most 120');
  const min = byPointer('/overlay/min_distance_mm');
  assert.equal(min.step, 100);
  assert.equal(min.sliderMax, 99900);
  assert.equal(rangeText(min), 'at least 0, less than 100000');
  assert.equal(byPointer('/matcher/sgbm/block_size').step, 1);
  assert.equal(stepFor('number', 0, 64), 0.01);
  assert.equal(stepFor('number', undefined, 5), 'any');
  assert.equal(roundToStep(alpha, 0.55000000001), 0.55);
  assert.equal(roundToStep(byPointer('/matcher/sgbm/block_size'), 4.6), 5);
});

test('groups: camera, matching, overlay, safety, streams, server, other', () => {
  assert.deepEqual(GROUPS.map((g) => g.id), ['camera', 'matching', 'overlay', 'safety', 'streams', 'server', 'other']);
  assert.equal(groupOf('/source/haze'), 'camera');
  assert.equal(groupOf('/rig/image_width_px'), 'camera');
  assert.equal(groupOf('/rectification/alpha'), 'camera');
  assert.equal(groupOf('/matcher/elas/beta'), 'matching');
  assert.equal(groupOf('/overlay/alpha'), 'overlay');
  assert.equal(groupOf('/nearest_surface/min_points'), 'safety');
  assert.equal(groupOf('/staleness/arm_limit_ms'), 'safety');
  assert.equal(groupOf('/streams/left/max_fps'), 'streams');
  assert.equal(groupOf('/server/port'), 'server');
  assert.equal(groupOf('/arm'), 'other');
});

test('labels: words, not the group root, not the unit again, not the matcher name', () => {
  assert.equal(labelOf('/overlay/alpha'), 'alpha');
  assert.equal(labelOf('/overlay/min_distance_mm', 'mm'), 'min distance');
  assert.equal(labelOf('/source/noise_sigma_dn', 'DN'), 'source · noise sigma');
  assert.equal(labelOf('/streams/overlay/jpeg_quality'), 'overlay · JPEG quality');
  assert.equal(labelOf('/matcher/elas/lr_threshold', 'px'), 'left-right threshold');
  assert.equal(labelOf('/matcher/type'), 'active matcher');
  assert.equal(byPointer('/rig/image_width_px').label, 'rig · image width');
});

test('effects and their notes', () => {
  assert.equal(effectNote(byPointer('/overlay/alpha')), '');
  assert.equal(effectNote(byPointer('/matcher/type')), 'applies after rebuild');
  assert.equal(effectNote(byPointer('/server/port')), 'applies after restart');
});

test('the matching group shows only the active matcher', () => {
  const list = widgets();
  assert.equal(matcherOf('/matcher/elas/beta'), 'elas');
  assert.equal(matcherOf('/matcher/type'), null);
  assert.equal(activeMatcher(params), 'elas');
  assert.deepEqual(widgetsOfGroup(list, 'matching', 'elas').map((w) => w.pointer),
                   ['/matcher/type', '/matcher/elas/preset', '/matcher/elas/speckle_size', '/matcher/elas/beta']);
  assert.deepEqual(widgetsOfGroup(list, 'matching', 'sgbm').map((w) => w.pointer),
                   ['/matcher/type', '/matcher/sgbm/block_size']);
  assert.equal(activeMatcher({matcher: {type: 'bm'}}), null);
  assert.equal(activeMatcher(null), null);
});

test('a schema that is not one is refused with a message saying what was expected', () => {
  for (const bad of [null, 42, [], {}, {properties: null}]) {
    const result = widgetsFromSchema(bad);
    assert.equal(result.ok, false);
    assert.match(result.error, /GET api\/v1\/params\/schema/);
  }
  const noParameters = widgetsFromSchema({properties: {name: {type: 'string', readOnly: true}}});
  assert.equal(noParameters.ok, false);
  assert.match(noParameters.error, /no changeable parameter/);
  const odd = widgetsFromSchema({properties: {
    a: {type: 'number', 'x-effect': 'soon'}, b: {type: 'array', 'x-effect': 'live'},
    c: {type: 'boolean', 'x-effect': 'live'},
  }});
  assert.equal(odd.ok, true);
  assert.deepEqual(odd.widgets.map((w) => w.pointer), ['/c']);
  assert.equal(odd.problems.length, 2);
  assert.match(odd.problems[0], /\/a: x-effect "soon"/);
});

test('JSON Pointers: escaping, values, the effective document', () => {
  assert.deepEqual(pointerSegments('/a~1b/c~0d'), ['a/b', 'c~d']);
  assert.equal(pointerFromSegments(['a/b', 'c~d']), '/a~1b/c~0d');
  assert.deepEqual(pointerSegments(''), []);
  assert.throws(() => pointerSegments('overlay/alpha'), /not a JSON Pointer/);
  assert.equal(valueAt(params, '/overlay/alpha'), 0.55);
  assert.equal(valueAt(params, '/overlay/missing'), undefined);
  assert.equal(valueAt(params, '/overlay/alpha/deeper'), undefined);
  assert.equal(effectiveDocument(params), params);
  assert.equal(effectiveDocument({params, changed: []}), params);
  assert.equal(effectiveDocument(null), null);
  assert.equal(effectiveDocument('x'), null);
});

test('displayed values: "—" when missing, objects summarised', () => {
  assert.equal(displayValue(byPointer('/overlay/alpha'), undefined), '—');
  assert.equal(displayValue(byPointer('/overlay/alpha'), 0.55), '0.55');
  assert.equal(displayValue(byPointer('/source/marine_snow'), true), 'on');
  assert.equal(displayValue(byPointer('/arm'), params.arm), '{name, dh}');
  assert.equal(displayValue(byPointer('/arm'), [1, 2, 3]), '3 values');
  const long = displayValue(byPointer('/name'), 'x'.repeat(100));
  assert.equal(long.length, 48);
  assert.ok(long.endsWith('…'), long);
});

test('entries are checked for their type; the range is left to the server', () => {
  const alpha = byPointer('/overlay/alpha');
  assert.deepEqual(parseEntry(alpha, ' 0.3 '), {ok: true, value: 0.3});
  assert.deepEqual(parseEntry(alpha, '1.5'), {ok: true, value: 1.5}, 'out of range is the server\'s to refuse');
  assert.deepEqual(parseEntry(alpha, '\u22120.5'), {ok: true, value: -0.5});
  assert.match(parseEntry(alpha, '').message, /expected a number, not ""/);
  assert.match(parseEntry(byPointer('/overlay/min_distance_mm'), 'abc').message, /expected a number in mm, not "abc"/);
  assert.match(parseEntry(byPointer('/matcher/sgbm/block_size'), '4.5').message, /whole number/);
  assert.deepEqual(parseEntry(byPointer('/source/marine_snow'), false), {ok: true, value: false});
  assert.match(parseEntry(byPointer('/source/marine_snow'), 'yes').message, /on or off/);
  assert.deepEqual(parseEntry(byPointer('/overlay/colormap'), 'rainbow'), {ok: true, value: 'rainbow'});
  assert.match(parseEntry(byPointer('/overlay/colormap'), 'jet').message, /one of rainbow, colour-blind-safe/);
  assert.deepEqual(parseEntry(byPointer('/server/bind'), ' 127.0.0.1 '), {ok: true, value: '127.0.0.1'});
  assert.match(parseEntry(byPointer('/arm'), 'x').message, /read-only/);
});

test('an entry becomes an RFC 7396 merge patch', () => {
  assert.deepEqual(mergePatchFor('/overlay/alpha', 0.3), {overlay: {alpha: 0.3}});
  assert.deepEqual(mergePatchFor('/streams/overlay/max_fps', 5), {streams: {overlay: {max_fps: 5}}});
  assert.deepEqual(mergePatchFor('/a~1b', true), {'a/b': true});
  assert.throws(() => mergePatchFor('', 1), /pointer below the document/);
  assert.deepEqual(leafPointers({overlay: {alpha: 0.3, colormap: 'rainbow'}, source: {fps: 3}}),
                   ['/overlay/alpha', '/overlay/colormap', '/source/fps']);
});

test('the server\'s 422 problems go to the widgets they name', () => {
  // As server/app/control_service.cpp answers {"overlay": {"alpha": 1.5}}.
  const answer = {
    ok: false, status: 422, body: null,
    problem: {
      code: 'invalid_params', status: 422,
      message: 'nothing was changed: /overlay/alpha: expected at most 1',
      problems: [{expected: 'at most 1', path: '/overlay/alpha', value: 1.5}],
    },
  };
  const {byPointer: messages, general} = refusalMessages(answer, ['/overlay/alpha']);
  assert.equal(messages.get('/overlay/alpha'), 'Refused: expected at most 1 (got 1.5)');
  assert.deepEqual(general, []);

  // A cross-field rule names the other end; a problem elsewhere is general.
  const two = refusalMessages({
    problems: [
      {expected: 'below /overlay/max_distance_mm = 1500.0', path: '/overlay/min_distance_mm', value: 5000},
      {expected: 'read-only: not a parameter', path: '/name', value: 'q'},
    ],
  }, ['/overlay/min_distance_mm']);
  assert.equal(two.byPointer.get('/overlay/min_distance_mm'),
               'Refused: expected below /overlay/max_distance_mm = 1500.0 (got 5000)');
  assert.deepEqual(two.general, ['/name: Refused: expected read-only: not a parameter (got "q")']);

  // A whole object refused (an unknown key under /overlay) goes to what was sent below it.
  const above = refusalMessages({problems: [{path: '/overlay', expected: 'no property "x"'}]},
                                ['/overlay/alpha']);
  assert.equal(above.byPointer.get('/overlay/alpha'), 'Refused: expected no property "x"');
});

test('a refusal without problems (403, no answer) is general and on the one widget sent', () => {
  const forbidden = {
    ok: false, status: 403,
    problem: {code: 'forbidden', message: 'an observer may read but not change anything', status: 403},
  };
  const {byPointer: messages, general} = refusalMessages(forbidden, ['/overlay/alpha']);
  assert.equal(general[0], 'Refused: an observer may read but not change anything (403)');
  assert.equal(messages.get('/overlay/alpha'), general[0]);
  const lost = refusalMessages({ok: false, status: 0, problem: null, error: 'connection refused'}, []);
  assert.deepEqual(lost.general, ['Refused: connection refused']);
  assert.equal(lost.byPointer.size, 0);
});

test('"save current as" holds the live and rebuild values, not the restart ones', () => {
  const patch = presetPatchFromParams(params, widgets());
  assert.deepEqual(patch, {
    source: {fps: 12, noise_sigma_dn: 2, marine_snow: true},
    matcher: {type: 'elas', sgbm: {block_size: 5}, elas: {preset: 'robotics', speckle_size: 200, beta: 0.02}},
    overlay: {min_distance_mm: 100, alpha: 0.55, colormap: 'rainbow'},
    staleness: {stereo_limit_ms: 1000},
    nearest_surface: {alarm_distance_mm: 50},
    streams: {overlay: {jpeg_quality: 80}},
  });
});

test('preset names and the preset list', () => {
  assert.equal(presetNameProblem('dive-3.b_x'), null);
  assert.match(presetNameProblem(''), /type a name/);
  assert.match(presetNameProblem('bad name'), /1-64 characters of A-Z a-z 0-9 \. _ -/);
  assert.match(presetNameProblem('x'.repeat(65)), /not a preset name/);
  assert.deepEqual(presetList({presets: [
    {name: 'turbid', patch: {source: {haze: 0.9}}},
    {name: 'clear-water', patch: {source: {haze: 0.15, marine_snow: false}}},
    {nope: 1},
  ]}), [
    {name: 'clear-water', pointers: ['/source/haze', '/source/marine_snow']},
    {name: 'turbid', pointers: ['/source/haze']},
  ]);
  assert.equal(presetSummary(['/source/haze', '/source/fps']), 'sets /source/haze, /source/fps');
  assert.equal(presetSummary(['/source/haze', '/source/fps', '/overlay/alpha', '/overlay/colormap', '/matcher/type']),
               'sets 5 parameters of source, overlay, matcher');
  assert.deepEqual(presetList(null), []);
  assert.deepEqual(presetList({presets: 'x'}), []);
});

test('one PATCH in flight: newer values replace each other, the last one is sent', () => {
  const sender = new LatestValueSender();
  assert.equal(sender.offer(0.1), true);
  assert.equal(sender.busy, true);
  assert.equal(sender.offer(0.2), false);
  assert.equal(sender.offer(0.3), false);
  assert.deepEqual(sender.done(), {send: true, value: 0.3});
  assert.equal(sender.busy, true, 'the pending value is now in flight');
  assert.deepEqual(sender.done(), {send: false});
  assert.equal(sender.busy, false);
  assert.equal(sender.offer(0.4), true);
});
