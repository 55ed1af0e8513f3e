// The rectified left camera image (Fig. 23's approach layout), /stream/left.mjpg.
import {videoWindow} from './video.js';

export const WINDOW = {id: 'left', title: 'Left camera'};
export const mountWindow =
    videoWindow({path: 'stream/left.mjpg', caption: 'Left camera, rectified'});
