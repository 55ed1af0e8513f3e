// The distance map: every pixel coloured by its distance from the tool tip, without the
// camera image under it, /stream/distance.mjpg.
import {videoWindow} from './video.js';

export const WINDOW = {id: 'distance', title: 'Distance map'};
export const mountWindow =
    videoWindow({path: 'stream/distance.mjpg', caption: 'Distance map, colour only'});
