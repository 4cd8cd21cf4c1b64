// ipilc: integrated predictive iterative learning control on a CARIMA model, header-only.
// What a user calls; the sample QP's internals (ipilc/detail/qp.hpp) come with the controller, the
// paper's cases (ipilc/detail/paper_cases.hpp) are included where they are used.
#pragma once

#include "ipilc/types.hpp"
#include "ipilc/settings.hpp"
#include "ipilc/model.hpp"
#include "ipilc/task.hpp"
#include "ipilc/gains.hpp"
#include "ipilc/constraints.hpp"
#include "ipilc/batch.hpp"
#include "ipilc/reference.hpp"
#include "ipilc/limiter.hpp"
#include "ipilc/controller.hpp"
#include "ipilc/adaptive.hpp"
#include "ipilc/plant.hpp"
#include "ipilc/run.hpp"
#include "ipilc/cost.hpp"
