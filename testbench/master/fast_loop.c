/* The master's compiled tick loop (testbench.master.fast_loop): the ticks between two
 * block calls of a run with one Co-Simulation FMU and prescribed plants (outputs known in
 * advance), no faults, no feedthrough. It does exactly what FixedStepAlgorithm.step does for
 * such a tick, in the same order and with the same floating-point values:
 *
 *   1. every period_ticks: the FMU's outputs onto the bus (get, finiteness check), then the
 *      prescribed plants' rows for this tick;
 *   4. the bus is row k of the trace;
 *   5. every period_ticks: the FMU's inputs from the bus, doStep(times[k], period);
 *
 * and step 1 of the tick where the master acts again.
 *
 * It calls no Python and knows nothing but the FMI functions it is given. Anything unusual
 * (a failed call, a non-finite output, an FMU that asks to end) stops the loop and is left to
 * the Python master, which words the error or ends the run exactly as its own path does.
 */

#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

typedef int (*set2_t)(void *, const uint32_t *, size_t, const double *);
typedef int (*set3_t)(void *, const uint32_t *, size_t, const double *, size_t);
typedef int (*get2_t)(void *, const uint32_t *, size_t, double *);
typedef int (*get3_t)(void *, const uint32_t *, size_t, double *, size_t);
typedef int (*step2_t)(void *, double, double, int);
typedef int (*step3_t)(void *, double, double, bool, bool *, bool *, bool *, double *);

typedef struct {
    const double *rows; /* row j: the outputs at tick j * period_ticks */
    const int64_t *bus_idx;
    int64_t n_out;
    int64_t period_ticks;
} tb_table;

typedef struct {
    void *component;
    void *set_real, *get_real, *do_step;
    int64_t fmi3;
    const uint32_t *in_vr; double *in_buf; const int64_t *in_idx; int64_t n_in;
    const uint32_t *out_vr; double *out_buf; const int64_t *out_idx; int64_t n_out;
    bool *flags; /* FMI 3: eventHandlingNeeded, terminateSimulation, earlyReturn */
    double *last_time;
    int64_t period_ticks;
    double period;
    const tb_table *tables;
    int64_t n_tables;
    double *bus;
    int64_t n_bus;
    double *values; /* the trace, n_cols per row */
    int64_t n_cols;
    const double *times;
    int64_t phase;  /* out: why the loop stopped (TB_*) */
    int64_t status; /* out: the FMI status of the call that stopped it */
} tb_loop;

enum { TB_DONE = 0, TB_READ = 1, TB_SET = 2, TB_STEP = 3 };

static int read_outputs(tb_loop *L)
{
    size_t n = (size_t)L->n_out;
    int status = L->fmi3
        ? ((get3_t)L->get_real)(L->component, L->out_vr, n, L->out_buf, n)
        : ((get2_t)L->get_real)(L->component, L->out_vr, n, L->out_buf);
    if (status > 1) {
        L->status = status;
        return 0;
    }
    /* The Python master tests the plain sum (NaN and inf survive it); a sum near overflow
     * is handed back too, and Python decides. */
    double sum = 0.0;
    for (int64_t i = 0; i < L->n_out; ++i)
        sum += L->out_buf[i];
    if (!isfinite(sum) || fabs(sum) > 1e300) {
        L->status = status;
        return 0;
    }
    for (int64_t i = 0; i < L->n_out; ++i)
        L->bus[L->out_idx[i]] = L->out_buf[i];
    return 1;
}

static int step_fmu(tb_loop *L, int64_t k)
{
    int status;
    if (L->n_in) {
        size_t n = (size_t)L->n_in;
        for (int64_t i = 0; i < L->n_in; ++i)
            L->in_buf[i] = L->bus[L->in_idx[i]];
        status = L->fmi3
            ? ((set3_t)L->set_real)(L->component, L->in_vr, n, L->in_buf, n)
            : ((set2_t)L->set_real)(L->component, L->in_vr, n, L->in_buf);
        if (status > 1) {
            L->phase = TB_SET;
            L->status = status;
            return 0;
        }
    }
    double t = L->times[k];
    if (L->fmi3) {
        bool *f = L->flags;
        status = ((step3_t)L->do_step)(L->component, t, L->period, true, &f[0], &f[1], &f[2],
                                       L->last_time);
        if (status <= 1 && !f[1])
            return 1;
    } else {
        status = ((step2_t)L->do_step)(L->component, t, L->period, 1);
        if (status <= 1)
            return 1;
    }
    L->phase = TB_STEP;
    L->status = status;
    return 0;
}

static void read_tables(tb_loop *L, int64_t k)
{
    for (int64_t p = 0; p < L->n_tables; ++p) {
        const tb_table *tab = &L->tables[p];
        if (k % tab->period_ticks)
            continue;
        const double *row = tab->rows + (k / tab->period_ticks) * tab->n_out;
        for (int64_t i = 0; i < tab->n_out; ++i)
            L->bus[tab->bus_idx[i]] = row[i];
    }
}

/* The rest of tick `first` (its blocks were called: its row, the FMU's step), whole ticks up
 * to `end` (exclusive), then step 1 of tick `end` (the plants' outputs onto the bus: the
 * Python master goes on from its step 2). Returns the tick the master goes on with: `end`
 * (phase TB_DONE), a tick whose outputs it must read itself (TB_READ, nothing of that tick
 * done), or the tick whose set or step failed (TB_SET, TB_STEP: its row is complete). */
int64_t tb_run(tb_loop *L, int64_t first, int64_t end)
{
    const int64_t pt = L->period_ticks;
    const size_t row_bytes = (size_t)L->n_bus * sizeof(double);
    L->phase = TB_DONE;
    for (int64_t k = first;; ++k) {
        if (k != first) {
            if (k % pt == 0 && !read_outputs(L)) {
                L->phase = TB_READ;
                return k;
            }
            read_tables(L, k);
        }
        if (k == end)
            return end;
        memcpy(L->values + k * L->n_cols, L->bus, row_bytes);
        if (k % pt == 0 && !step_fmu(L, k))
            return k;
    }
}
