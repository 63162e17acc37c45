/* core/camera.h: pinhole cameras and primary rays.
 *
 * Owns: the two camera kinds of the format, reduced to one representation
 * (position, orthonormal u v w, near-plane rectangle, distance, resolution),
 * and the ray through the centre of pixel (i, j), row 0 at the top
 * (docs/FORMAT.md §5). Camera transforms apply to the position as a point and to
 * gaze and up as directions before the basis is built; a scaling along the gaze
 * moves the image plane (the zoom of §5).
 *
 * Not here: parsing (scene_file.c), pixel loops (integrator.c). */
#ifndef TESSERA_CORE_CAMERA_H
#define TESSERA_CORE_CAMERA_H

#include "core/vec3.h"
#include "core/xform.h"

#define CAMERA_NAME_MAX 256
/* Largest accepted image side and pixel count. */
#define CAMERA_MAX_SIDE 32768
#define CAMERA_MAX_PIXELS ((long long)1 << 28)

struct camera {
    int id;
    int line; /* line of its ImageName in the scene file, 0 if none */
    int col;  /* and its column (JSON only), 0 if none */
    int width, height;
    vec3 pos;
    vec3 u, v, w;     /* right, up, backwards (w = -gaze), unit length */
    float l, r, b, t; /* near-plane rectangle */
    float dist;       /* image-plane distance along -w */
    char image_name[CAMERA_NAME_MAX];
};

/* Standard camera. `world_from_camera` is applied to pos, gaze and up first.
 * Returns 0, or -1 when gaze or up are zero or parallel (no basis). */
int camera_init(struct camera *c, vec3 pos, vec3 gaze, vec3 up, const float near_plane[4],
                float near_dist, int width, int height, mat4 world_from_camera);

/* Look-at camera: gaze = gaze_point - pos, FovY the full vertical angle in
 * degrees, t = d tan(FovY/2), r = t W/H (docs/FORMAT.md §5). */
int camera_init_lookat(struct camera *c, vec3 pos, vec3 gaze_point, vec3 up, float fovy_deg,
                       float near_dist, int width, int height, mat4 world_from_camera);

/* The ray through the centre of pixel (i, j): origin at the camera, unit
 * direction, t in (0, inf). */
ray camera_ray(const struct camera *c, int i, int j);

#endif
