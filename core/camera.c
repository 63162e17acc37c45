/* core/camera.c: see camera.h. The basis and pixel mapping follow the CENG795
 * HW1 text as written down in docs/FORMAT.md §5:
 *   w = -normalize(gaze), u = normalize(up x w), v = w x u,
 *   s = e - d w + (l + (i + 0.5)(r - l)/W) u + (t - (j + 0.5)(t - b)/H) v. */
#include "core/camera.h"

#include <math.h>
#include <string.h>

int camera_init(struct camera *c, vec3 pos, vec3 gaze, vec3 up, const float near_plane[4],
                float near_dist, int width, int height, mat4 world_from_camera)
{
    vec3 g0 = gaze;
    vec3 e = xform_point(world_from_camera, pos);
    vec3 g = xform_vector(world_from_camera, gaze);
    vec3 up_w = xform_vector(world_from_camera, up);
    float g0len = vec3_length(g0), glen = vec3_length(g);
    if (!(g0len > 0.0f) || !(glen > 0.0f))
        return -1;
    vec3 w = vec3_scale(g, -1.0f / glen);
    vec3 u = vec3_cross(up_w, w);
    if (!(vec3_length(u) > 1e-12f))
        return -1;
    u = vec3_normalize(u);
    vec3 v = vec3_cross(w, u);
    memset(c->image_name, 0, sizeof c->image_name);
    c->pos = e;
    c->u = u;
    c->v = v;
    c->w = w;
    c->l = near_plane[0];
    c->r = near_plane[1];
    c->b = near_plane[2];
    c->t = near_plane[3];
    /* a transform that scales the gaze moves the image plane with it (zoom) */
    c->dist = near_dist * (glen / g0len);
    c->width = width;
    c->height = height;
    return 0;
}

int camera_init_lookat(struct camera *c, vec3 pos, vec3 gaze_point, vec3 up, float fovy_deg,
                       float near_dist, int width, int height, mat4 world_from_camera)
{
    float t = near_dist * tanf(fovy_deg * (float)M_PI / 360.0f);
    float r = t * (float)width / (float)height;
    float np[4] = {-r, r, -t, t};
    return camera_init(c, pos, vec3_sub(gaze_point, pos), up, np, near_dist, width, height,
                       world_from_camera);
}

ray camera_ray(const struct camera *c, int i, int j)
{
    float su = c->l + ((float)i + 0.5f) * (c->r - c->l) / (float)c->width;
    float sv = c->t - ((float)j + 0.5f) * (c->t - c->b) / (float)c->height;
    vec3 d =
        vec3_add(vec3_add(vec3_scale(c->w, -c->dist), vec3_scale(c->u, su)), vec3_scale(c->v, sv));
    ray r;
    r.o = c->pos;
    r.d = vec3_normalize(d);
    r.tmin = 0.0f;
    r.tmax = INFINITY;
    return r;
}
