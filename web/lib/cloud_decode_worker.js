// Decodes cloud messages off the page's thread (shared/cloud.mjs). A full cloud is about a
// million points: decoding it on the main thread stalls the video and the controls for as long.
// In: {id, buffer} (transferred). Out: {id, ok: true, cloud, decodeMs} with the typed arrays
// transferred back, or {id, ok: false, message}.
import {decodeCloud} from '../shared/cloud.mjs';

self.onmessage = async (event) => {
  const {id, buffer} = event.data;
  const started = performance.now();
  try {
    const cloud = await decodeCloud(buffer);
    // The pixel list is not drawn: leave it behind instead of copying it across.
    delete cloud.pixels;
    self.postMessage({id, ok: true, cloud, decodeMs: performance.now() - started},
                     [cloud.positionsMm.buffer, cloud.rgb.buffer, cloud.distanceMm.buffer]);
  } catch (error) {
    self.postMessage({id, ok: false, message: String(error?.message ?? error)});
  }
};
