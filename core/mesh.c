/* core/mesh.c: see mesh.h. */
#include "core/mesh.h"

#include <stdlib.h>
#include <string.h>

#include "base/xmalloc.h"

struct mesh *mesh_new(uint32_t nverts, uint32_t ntris)
{
    struct mesh *m = xcalloc(1, sizeof *m);
    m->refs = 1;
    pthread_mutex_init(&m->mu, NULL);
    m->nverts = nverts;
    m->ntris = ntris;
    m->pos = xmallocarray(nverts ? nverts : 1, sizeof *m->pos);
    m->tris = xmallocarray(ntris ? 3 * (size_t)ntris : 1, sizeof *m->tris);
    return m;
}

struct mesh *mesh_from_ply(struct ply_mesh *pm)
{
    struct mesh *m = xcalloc(1, sizeof *m);
    m->refs = 1;
    pthread_mutex_init(&m->mu, NULL);
    m->nverts = pm->nverts;
    m->ntris = pm->ntris;
    /* float[3] triples and vec3 share one layout */
    _Static_assert(sizeof(vec3) == 3 * sizeof(float), "vec3 must be three packed floats");
    m->pos = (vec3 *)(void *)pm->pos;
    m->tris = pm->tris;
    if (!m->pos)
        m->pos = xmalloc(sizeof *m->pos);
    if (!m->tris)
        m->tris = xmalloc(sizeof *m->tris);
    pm->pos = NULL;
    pm->tris = NULL;
    pm->nverts = pm->ntris = 0;
    return m;
}

struct mesh *mesh_retain(struct mesh *m)
{
    __atomic_add_fetch(&m->refs, 1, __ATOMIC_RELAXED);
    return m;
}

void mesh_destroy(struct mesh **mp)
{
    if (!mp || !*mp)
        return;
    struct mesh *m = *mp;
    *mp = NULL;
    if (__atomic_sub_fetch(&m->refs, 1, __ATOMIC_ACQ_REL) > 0)
        return;
    free(m->pos);
    free(m->tris);
    free(m->normals);
    free(m->tri_owner);
    bvh_destroy(&m->bvh);
    pthread_mutex_destroy(&m->mu);
    free(m);
}

void mesh_compute_normals(struct mesh *m)
{
    pthread_mutex_lock(&m->mu);
    if (m->normals) {
        pthread_mutex_unlock(&m->mu);
        return;
    }
    vec3 *n = xcalloc(m->nverts ? m->nverts : 1, sizeof *n);
    for (uint32_t i = 0; i < m->ntris; i++) {
        const uint32_t *t = &m->tris[3 * (size_t)i];
        vec3 v0 = m->pos[t[0]], v1 = m->pos[t[1]], v2 = m->pos[t[2]];
        /* unnormalised cross product: weight by twice the face area */
        vec3 fn = vec3_cross(vec3_sub(v1, v0), vec3_sub(v2, v0));
        for (int k = 0; k < 3; k++)
            n[t[k]] = vec3_add(n[t[k]], fn);
    }
    for (uint32_t i = 0; i < m->nverts; i++)
        n[i] = vec3_normalize(n[i]);
    m->normals = n;
    pthread_mutex_unlock(&m->mu);
}

void mesh_commit(struct mesh *m, int nthreads)
{
    pthread_mutex_lock(&m->mu);
    if (!m->bvh)
        m->bvh = bvh_build_triangles(m->pos, m->tris, m->ntris, nthreads);
    /* written only while different: an earlier commit's readers are rendering */
    if (m->view.pos != m->pos)
        m->view.pos = m->pos;
    if (m->view.tris != m->tris)
        m->view.tris = m->tris;
    if (m->view.normals != m->normals)
        m->view.normals = m->normals; /* read only for smooth triangles (accel.c) */
    if (m->view.tri_owner != m->tri_owner)
        m->view.tri_owner = m->tri_owner;
    if (m->view.bvh != m->bvh)
        m->view.bvh = m->bvh;
    pthread_mutex_unlock(&m->mu);
}

size_t mesh_bytes(const struct mesh *m)
{
    size_t b = (size_t)m->nverts * sizeof(vec3) + (size_t)m->ntris * 3 * sizeof(uint32_t);
    if (m->normals)
        b += (size_t)m->nverts * sizeof(vec3);
    if (m->tri_owner)
        b += (size_t)m->ntris * sizeof(uint32_t);
    return b;
}

const uint8_t *mesh_content_key(struct mesh *m,
                                void (*hash)(void *ctx, const void *p, size_t n, uint8_t out[32]),
                                void *ctx)
{
    pthread_mutex_lock(&m->mu);
    if (!m->has_key) {
        /* positions then triangles, as one byte string */
        size_t np = (size_t)m->nverts * sizeof *m->pos, nt = (size_t)m->ntris * 3 * sizeof *m->tris;
        uint8_t *buf = xmalloc(np + nt + 8);
        memcpy(buf, &m->nverts, 4);
        memcpy(buf + 4, &m->ntris, 4);
        memcpy(buf + 8, m->pos, np);
        memcpy(buf + 8 + np, m->tris, nt);
        hash(ctx, buf, np + nt + 8, m->key);
        free(buf);
        m->has_key = 1;
    }
    pthread_mutex_unlock(&m->mu);
    return m->key;
}
