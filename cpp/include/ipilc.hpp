// ipilc: integrated predictive iterative learning control on a CARIMA model, header-only.
#pragma once

#include "ipilc/types.hpp"
#include "ipilc/model.hpp"
#include "ipilc/task.hpp"
#include "ipilc/gains.hpp"
#include "ipilc/constraints.hpp"
#include "ipilc/qp.hpp"
#include "ipilc/batch.hpp"
#include "ipilc/reference.hpp"
#include "ipilc/controller.hpp"
#include "ipilc/adaptive.hpp"
#include "ipilc/plant.hpp"
#include "ipilc/run.hpp"
#include "ipilc/paper_cases.hpp"
