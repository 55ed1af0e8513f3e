// The rectified right camera image, /stream/right.mjpg.
import {videoWindow} from './video.js';

export const WINDOW = {id: 'right', title: 'Right camera'};
export const mountWindow =
    videoWindow({path: 'stream/right.mjpg', caption: 'Right camera, rectified'});
