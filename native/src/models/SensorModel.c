/* SensorModel.c: the attitude and body-rate sensor model (plant_models/SensorModel.py) over qc_sensor.
 *
 * Inputs: the true attitude and body rates (roll, pitch, yaw, p, q, r, from the plant). Outputs: the measurement
 * of the start of the step (roll_meas, ..., r_meas, to the controller), 0 before the first step. The noise and the
 * bias walk are counter-based (qc_noise.c): a restored FMU state replays the same draws. Every parameter but delay
 * and seed is tunable. A measurement that becomes non-finite fails the step, naming the time and the channel.
 */
#include "SensorModel_vars.h"
#include "qc_sensor.h"

#define CHANNEL_VRS(stem)                                                                                               \
    {QC_VR_##stem##_roll, QC_VR_##stem##_pitch, QC_VR_##stem##_yaw, QC_VR_##stem##_p, QC_VR_##stem##_q, QC_VR_##stem##_r}

static const int IN[QC_SENSOR_CHANNELS] = {QC_VR_roll, QC_VR_pitch, QC_VR_yaw, QC_VR_p, QC_VR_q, QC_VR_r};
static const int OUT[QC_SENSOR_CHANNELS] = {QC_VR_roll_meas, QC_VR_pitch_meas, QC_VR_yaw_meas,
                                            QC_VR_p_meas,    QC_VR_q_meas,     QC_VR_r_meas};
static const int NOISE[QC_SENSOR_CHANNELS] = CHANNEL_VRS(noise);
static const int BIAS[QC_SENSOR_CHANNELS] = CHANNEL_VRS(bias);
static const int WALK[QC_SENSOR_CHANNELS] = CHANNEL_VRS(bias_walk);
static const int QUANTUM[QC_SENSOR_CHANNELS] = CHANNEL_VRS(quantum);
static const int LOWPASS[QC_SENSOR_CHANNELS] = CHANNEL_VRS(lowpass);

static void read_params(const double *v, qc_sensor_params *p)
{
    for (int i = 0; i < QC_SENSOR_CHANNELS; i++) {
        p->noise[i] = v[NOISE[i]];
        p->bias[i] = v[BIAS[i]];
        p->bias_walk[i] = v[WALK[i]];
        p->quantum[i] = v[QUANTUM[i]];
        p->lowpass[i] = v[LOWPASS[i]];
    }
    p->delay = v[QC_VR_delay];
    p->seed = v[QC_VR_seed];
}

static int init(void *core, const double *v, double t0, qc_msg *err)
{
    qc_sensor_params p;
    (void)t0;
    read_params(v, &p);
    return qc_sensor_init(core, &p, err);
}

static int retune(void *core, const double *v, qc_msg *err)
{
    qc_sensor_params p;
    read_params(v, &p);
    return qc_sensor_retune(core, &p, err);
}

static void publish(void *core, double *v)
{
    const qc_sensor *s = core;
    for (int i = 0; i < QC_SENSOR_CHANNELS; i++)
        v[OUT[i]] = s->out[i];
}

static int step(void *core, double *v, double t, double h, qc_msg *err)
{
    double x[QC_SENSOR_CHANNELS];
    for (int i = 0; i < QC_SENSOR_CHANNELS; i++)
        x[i] = v[IN[i]];
    if (qc_sensor_step(core, t, h, x, err) != QC_OK)
        return QC_FAIL;
    publish(core, v);
    return QC_OK;
}

static int check(const void *core, const double *v, qc_msg *err)
{
    (void)v;
    return qc_sensor_check(core, err);
}

const qc_model QC_MODEL = {
    .name = QC_MODEL_NAME,
    .n_vars = QC_N_VARS,
    .vars = QC_VARS,
    .core_size = sizeof(qc_sensor),
    .init = init,
    .retune = retune,
    .publish = publish,
    .step = step,
    .refresh = NULL,
    .refresh_checked = NULL,
    .check = check,
};
