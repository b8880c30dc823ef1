/* whitted_waves.c - Whitted's recursion over a packet of eye hits
 * (whitted.h: whitted_radiance_packet): with the eye hits' first shadow rays
 * traced ahead as packets (whitted_shadows.c), the mirror and refracted rays
 * traced generation by generation as waves through scene_trace_packet, each
 * hit shaded by the recursion's own code (whitted_shading.h) and summed in
 * its order of operations, so the pixels keep their bits. */
#include "whitted.h"

#include <stdatomic.h>

#include "scene_packet_lanes.h"
#include "whitted_lanes.h"

static atomic_int packet_recursion_off;

void whitted_packet_recursion(int on) { atomic_store(&packet_recursion_off, !on); }

static atomic_int counting;
static atomic_long counted_waves, counted_arrays, counted_rows;

void whitted_wave_counting(int on)
{
    atomic_store(&counted_waves, 0), atomic_store(&counted_arrays, 0), atomic_store(&counted_rows, 0);
    atomic_store(&counting, on);
}

whitted_wave_counts whitted_wave_counted(void)
{
    whitted_wave_counts n = {atomic_load(&counted_waves), atomic_load(&counted_arrays), atomic_load(&counted_rows)};
    return n;
}

bool whitted_packet_serves(const whitted *w)
{
    return !atomic_load_explicit(&packet_recursion_off, memory_order_relaxed) && !w->tree && !w->caustics &&
           !w->s->n_media && !w->stats;
}

/* The packet's recursion generation by generation: a wave is up to 8 rays
 * of one generation (of any lanes) and one kind, traced as one packet; each
 * hit is shaded as trace_at shades it, its mirror rays make one wave and its
 * refracted rays another (so no wave has more rays than the eye packet),
 * whose radiance comes back before the hits' own is summed, in trace_at's
 * order of operations: the same bits.
 * The secondary hits' shadow rays towards the eye hits' light go ahead as
 * packets too for waves of WAVE_AHEAD_MIN hits or more, where that pays
 * (whitted_secondary_shadows_pay). The hits the shading lanes serve
 * (whitted_lanes.h) are shaded four at a time, a last group of fewer than
 * LANES_MIN by the scalar code (docs/performance.md, "shading in lanes
 * (session 9)"). */
enum { WAVE_MAX = SCENE_PACKET_SIZE };
#ifndef LANES_MIN
#define LANES_MIN 3
#endif
#ifndef WAVE_AHEAD_MIN
#define WAVE_AHEAD_MIN 4
#endif

typedef struct {
    const whitted *w; /* per lane */
    const packet_scene *pk;
    int shadow_light; /* the light the hits' shadows go ahead to (-1: none) */
    bool lanes;       /* the hits the lanes serve are shaded four at a time (whitted_lanes.h) */
} wave_ctx;

/* The mirror or the refracted rays a wave sends on (one of each a hit at
 * most): the rays in lanes, as the next wave's packet query reads them. */
typedef struct {
    int n;
    packet_rays pr;
    path_state ps[WAVE_MAX];
    int lane[WAVE_MAX];
} wave_rays;

/* What trace_at keeps of a hit while its children are traced. */
typedef struct {
    bool scattered;  /* below the depth limit: L = local + the children's sum */
    bool direct;     /* that sum was computed by the recursion, in sum */
    bool tir_inside; /* scatter_rays.tir_inside */
    bool absorbs;    /* inside a medium: L *= absorption */
    int child[2];    /* scatter_rays' rays in the next wave, -1: not traced */
    rgb w[2];
    rgb local, sum, absorption;
} wave_hit;

/* Whether the path's medium dims the radiance coming back (transmittance
 * below 1): elsewhere trace_at's product with 1 changes no bit, so it is
 * left out. */
static inline bool wave_absorbs(const whitted *w, const path_state *ps)
{
    return ps->medium >= 0 && w->s->materials[w->s->objects[ps->medium].material].transmission == TRANSMIT_DISTANCE;
}

/* trace_at's plain path for ray r at surface si up to its children, which
 * go to *mirror and *refr (their indices there in h->child). */
static void wave_shade(const whitted *w, const ray *r, const path_state *ps, int lane, const surface_interaction *si,
                       const shadow_ahead *aheads, wave_hit *h, wave_rays *mirror, wave_rays *refr)
{
    surface_side side;
    arrival_at(w->s, si, r->dir, &side);
    offset_frame own;
    const offset_frame *of = hit_frame(aheads, si, &own);
    rgb L = local_shading_at(w, aheads, si, &side, of, v3_neg(r->dir), 0, true);
    h->local = L;
    h->scattered = ps->depth < w->max_depth;
    h->direct = false;
    h->child[0] = h->child[1] = -1;
    if (h->scattered) {
        const material *m = si->mat;
        if (m->disp.kind != DISPERSION_NONE && material_is_transmissive(m)) {
            h->direct = true;
            h->sum = whitted_scatter_spectral(w, r, si, &side, of, ps, L);
        } else {
            scatter_rays sc;
            ray child[2];
            wave_rays *to[2] = {mirror, refr};
            for (int c = 0; c < 2; c++)
                sc.r[c] = &child[c], sc.next[c] = &to[c]->ps[to[c]->n];
            scatter_rays_at(w, r, si, m, &side, of, ps, true, &sc);
            h->tir_inside = sc.tir_inside;
            for (int c = 0; c < 2; c++)
                if (sc.has[c]) {
                    wave_rays *q = to[c];
                    int i = q->n++;
                    packet_rays *pr = &q->pr;
                    pr->o[0][i] = child[c].org.x, pr->o[1][i] = child[c].org.y, pr->o[2][i] = child[c].org.z;
                    pr->d[0][i] = child[c].dir.x, pr->d[1][i] = child[c].dir.y, pr->d[2][i] = child[c].dir.z;
                    h->child[c] = i;
                    q->lane[i] = lane;
                    h->w[c] = sc.w[c];
                }
        }
    }
    h->absorbs = wave_absorbs(w, ps);
    if (h->absorbs)
        h->absorption = transmittance(w, ps, si->hit.t * v3_length(r->dir));
}

/* wave_shade's answers for a hit the lanes shaded (lane j of *ls): the
 * local shading, its children appended to *mirror and *refr; scattered:
 * the wave's rays are below the depth limit (one generation, one depth). */
static void wave_take_lane(const whitted *w, const lane_shading *ls, int j, const path_state *ps, int lane,
                           const surface_interaction *si, const ray *r, bool scattered, wave_hit *h,
                           wave_rays *mirror, wave_rays *refr)
{
    h->local = rgb_make(ls->L[0][j], ls->L[1][j], ls->L[2][j]);
    h->scattered = scattered;
    h->direct = false;
    h->tir_inside = false; /* (no TIR stays inside off these surfaces) */
    h->child[0] = h->child[1] = -1;
    for (int c = 0; c < 2; c++) {
        if (!(ls->has[c] >> j & 1))
            continue;
        wave_rays *q = c ? refr : mirror;
        int i = q->n++;
        for (int a = 0; a < 3; a++)
            q->pr.o[a][i] = ls->org[c][a][j], q->pr.d[a][i] = ls->dir[c][a][j];
        int medium = !c ? ps->medium : ls->enter >> j & 1 ? si->medium_inside : si->medium_outside;
        path_state next = {ps->depth + 1, rgb_make(ls->weight[c][0][j], ls->weight[c][1][j], ls->weight[c][2][j]),
                           medium, 0, c ? RAY_REFRACTED : RAY_MIRROR};
        q->ps[i] = next;
        q->lane[i] = lane;
        h->child[c] = i;
        h->w[c] = rgb_make(ls->w[c][0][j], ls->w[c][1][j], ls->w[c][2][j]);
    }
    h->absorbs = wave_absorbs(w, ps);
    if (h->absorbs)
        h->absorption = transmittance(w, ps, si->hit.t * v3_length(r->dir));
}

/* Radiance out[k] along ray k (k < n <= WAVE_MAX, of state ps[k], for lane
 * lane[k]); returns the rays that met a surface (bit k). The eye packet's
 * call: the rays r (also in lanes, rays, unless NULL) and their surfaces
 * given (bit k of given_found; also as arrays, hits, unless NULL), with
 * w[lane].shadows_ahead. A wave's: the rays in lanes alone (rays, lanes
 * n.. completed; r, given and hits NULL), of one kind. */
static unsigned wave_run(const wave_ctx *c, const ray *r, const packet_rays *rays, const path_state *ps,
                         const int *lane, int n, const surface_interaction *given, unsigned given_found,
                         const packet_finish *hits, rgb *out)
{
    const whitted *w0 = &c->w[lane[0]];
    surface_interaction own[WAVE_MAX];
    const surface_interaction *si = given ? given : own;
    unsigned found = given_found & ((1u << n) - 1);
    ray records[WAVE_MAX];
    packet_finish own_hits;
    if (!given) {
        /* the records the shadows ahead and the scalar shading read */
        packet_rays_records(rays, n, records);
        r = records;
        bool arrays;
        found = scene_trace_packet_hits(c->pk, w0->s, r, rays, (1u << n) - 1, ps[0].kind, w0->course_ties, own,
                                        &own_hits, &arrays);
        hits = arrays ? &own_hits : NULL;
        if (atomic_load_explicit(&counting, memory_order_relaxed))
            atomic_fetch_add(&counted_waves, 1), atomic_fetch_add(&counted_arrays, arrays);
    }
    shadow_ahead ahead[WAVE_MAX];
    if (!given) {
        /* a wave's hits take &ahead[k] whether or not their shadows went ahead (si NULL: none) */
        for (int k = 0; k < n; k++)
            ahead[k].si = NULL;
        if (c->shadow_light >= 0 && n >= WAVE_AHEAD_MIN)
            whitted_shadows_ahead(w0->s, c->pk, c->shadow_light, r, rays, own, hits, found, ahead);
    }
    wave_hit h[WAVE_MAX];
    wave_rays mirror, refr;
    mirror.n = refr.n = 0;
    /* the hits the lanes serve, four at a time: group g is hits
     * member[g][0 .. size[g]-1] */
    unsigned served = 0;
    lane_shading ls[WAVE_MAX / SHADE_LANES];
    int member[WAVE_MAX / SHADE_LANES][SHADE_LANES], size[WAVE_MAX / SHADE_LANES];
    int groups = 0;
    if (c->lanes) {
        lane_hits in;
        in.n = 0;
        bool count = !given && atomic_load_explicit(&counting, memory_order_relaxed);
        uint32_t object = UINT32_MAX; /* the last hit's object, and whether the lanes serve it */
        bool object_served = false;
        for (unsigned m = found; m; m &= m - 1) {
            int k = __builtin_ctz(m);
            if (si[k].hit.object != object)
                object = si[k].hit.object, object_served = whitted_lanes_serve_hit(w0->s, &si[k]);
            if (!object_served)
                continue;
            int j = in.n++;
            member[groups][j] = k;
            in.r[j] = &r[k], in.ps[j] = &ps[k], in.si[j] = &si[k];
            in.ahead[j] = given ? c->w[lane[k]].shadows_ahead : &ahead[k];
            served |= 1u << k;
            if (in.n == SHADE_LANES) {
                /* the arrays' lanes first .. first+3 where the group is those hits */
                in.first = member[groups][0];
                bool rows = hits && k - in.first == SHADE_LANES - 1;
                in.rays = rows ? rays : NULL, in.hits = rows ? hits : NULL;
                if (count && rows)
                    atomic_fetch_add(&counted_rows, 1);
                size[groups] = SHADE_LANES;
                whitted_shade_lanes(w0, &in, &ls[groups++]);
                in.n = 0;
            }
        }
        in.rays = NULL, in.hits = NULL;
        if (in.n >= LANES_MIN) {
            size[groups] = in.n;
            whitted_shade_lanes(w0, &in, &ls[groups++]);
        } else { /* a hit or two alone: the scalar code is cheaper */
            for (int j = 0; j < in.n; j++)
                served &= ~(1u << member[groups][j]);
        }
    }
    /* the children handed out group by group, then the other hits' (the
     * next waves' order is free: each ray's answer is its own) */
    const bool scattered = ps[0].depth < w0->max_depth;
    for (int g = 0; g < groups; g++) /* (w0: every lane's scene and settings are the same) */
        for (int j = 0; j < size[g]; j++) {
            int k = member[g][j];
            wave_take_lane(w0, &ls[g], j, &ps[k], lane[k], &si[k], &r[k], scattered, &h[k], &mirror, &refr);
        }
    for (unsigned m = found & ~served; m; m &= m - 1) {
        int k = __builtin_ctz(m);
        const whitted *w = &c->w[lane[k]];
        wave_shade(w, &r[k], &ps[k], lane[k], &si[k], given ? w->shadows_ahead : &ahead[k], &h[k],
                   &mirror, &refr);
    }
    for (unsigned m = ~found & ((1u << n) - 1); m; m &= m - 1) {
        int k = __builtin_ctz(m);
        out[k] = escape(&c->w[lane[k]], &r[k], &ps[k]);
    }
    /* the next wave: the mirror rays, then the refracted rays */
    rgb cL[2 * WAVE_MAX];
    unsigned mirror_found = 0;
    if (mirror.n) {
        packet_rays_complete(&mirror.pr, mirror.n);
        mirror_found = wave_run(c, NULL, &mirror.pr, mirror.ps, mirror.lane, mirror.n, NULL, 0, NULL, cL);
    }
    int m0 = mirror.n; /* where the refracted rays' answers begin */
    if (refr.n) {
        packet_rays_complete(&refr.pr, refr.n);
        wave_run(c, NULL, &refr.pr, refr.ps, refr.lane, refr.n, NULL, 0, NULL, cL + m0);
    }
    for (unsigned m = found; m; m &= m - 1) {
        int k = __builtin_ctz(m);
        const wave_hit *hk = &h[k];
        rgb L = hk->local;
        if (hk->scattered) {
            rgb S;
            if (hk->direct) {
                S = hk->sum;
            } else {
                S = rgb_gray(0);
                if (hk->child[0] >= 0) {
                    S = rgb_madd(S, hk->w[0], cL[hk->child[0]]);
                    if (hk->tir_inside && (mirror_found >> hk->child[0] & 1))
                        S = rgb_add(S, L);
                }
                if (hk->child[1] >= 0)
                    S = rgb_madd(S, hk->w[1], cL[m0 + hk->child[1]]);
            }
            L = rgb_add(L, S);
        }
        if (hk->absorbs)
            L = rgb_mul(L, hk->absorption);
        out[k] = L;
    }
    return found;
}

/* Every eye ray's state and lane (the same for every packet). */
_Static_assert(SCENE_PACKET_SIZE == 8, "eye_state and eye_lane list 8 lanes");
#define EYE_STATE {0, {1, 1, 1}, -1, 0, RAY_CAMERA}
static const path_state eye_state[SCENE_PACKET_SIZE] = {EYE_STATE, EYE_STATE, EYE_STATE, EYE_STATE,
                                                        EYE_STATE, EYE_STATE, EYE_STATE, EYE_STATE};
#undef EYE_STATE
static const int eye_lane[SCENE_PACKET_SIZE] = {0, 1, 2, 3, 4, 5, 6, 7};

void whitted_radiance_packet(const whitted w[SCENE_PACKET_SIZE], const packet_scene *pk,
                             const ray r[SCENE_PACKET_SIZE], const packet_rays *rays,
                             const surface_interaction si[SCENE_PACKET_SIZE], const packet_finish *hits,
                             unsigned found, unsigned active, rgb out[SCENE_PACKET_SIZE])
{
    wave_ctx c = {w, pk, -1, whitted_lanes_serve_scene(w->s)};
    for (unsigned m = active; m; m &= m - 1) {
        const shadow_ahead *a = w[__builtin_ctz(m)].shadows_ahead;
        if (a && a->si) {
            if (whitted_secondary_shadows_pay(w->s, pk, (int)a->light))
                c.shadow_light = (int)a->light;
            break;
        }
    }
    /* the active lanes are 0 .. n-1 (render.c's packets) */
    int n = __builtin_ctz(~active); /* (popcount is a libgcc call without -mpopcnt) */
    wave_run(&c, r, rays, eye_state, eye_lane, n, si, found, hits, out);
}
