# Cross build of the Cortex-M4F firmware_sim (arm-none-eabi-g++, newlib with semihosting).
# EIGEN: the directory that holds Eigen/Core (run.sh finds Debian's or cmeel-eigen's).
EIGEN ?= /usr/include/eigen3
BUILD ?= build
ROOT := $(abspath $(dir $(lastword $(MAKEFILE_LIST)))/../..)
HERE := $(ROOT)/firmware_sim/cortex-m4

CXX := arm-none-eabi-g++
CC := arm-none-eabi-gcc
SIZE := arm-none-eabi-size
ARCH := -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard
# NDEBUG: no eigen_assert/assert code on the target (sizes are fixed and checked at compile time).
# EIGEN_DONT_VECTORIZE, EIGEN_MAX_ALIGN_BYTES=0: the M4 has no SIMD unit Eigen could use, so
# 16-byte alignment of fixed-size objects would only waste RAM.
DEFS := -DNDEBUG -DEIGEN_DONT_VECTORIZE -DEIGEN_MAX_ALIGN_BYTES=0
OPT := -O2 -ffunction-sections -fdata-sections -fstack-usage -Wall -Wextra -Wdouble-promotion -Werror
CXXFLAGS := $(ARCH) $(OPT) $(DEFS) -std=c++17 -fno-exceptions -fno-rtti -fno-threadsafe-statics \
            -fno-use-cxa-atexit -isystem $(EIGEN) -I $(ROOT)/cpp/include
CFLAGS := $(ARCH) $(OPT) -std=c11
comma := ,
WRAP := malloc calloc realloc memalign posix_memalign _malloc_r _calloc_r _realloc_r _memalign_r _sbrk
LDFLAGS = $(ARCH) --specs=rdimon.specs -nostartfiles -T $(HERE)/link.ld -Wl,--gc-sections \
           -Wl,-Map=$@.map $(addprefix -Wl$(comma)--wrap=,$(WRAP))

.PHONY: all
all: $(BUILD)/ipilc-m4.elf $(BUILD)/baseline.elf $(BUILD)/adaptive.elf $(BUILD)/constrained.elf $(BUILD)/wood-berry.elf \
     $(BUILD)/wood-berry-box.elf $(BUILD)/wood-berry-limited.elf

$(BUILD)/ipilc-m4.elf: $(BUILD)/main.o $(BUILD)/startup.o $(HERE)/link.ld
	$(CXX) $(LDFLAGS) -o $@ $(BUILD)/main.o $(BUILD)/startup.o

# The same image without the controller (main.cpp, IPILC_M4_BASELINE): flash and RAM by difference.
$(BUILD)/baseline.elf: $(BUILD)/baseline.o $(BUILD)/startup.o $(HERE)/link.ld
	$(CXX) $(LDFLAGS) -o $@ $(BUILD)/baseline.o $(BUILD)/startup.o

# Adaptive IPILC on a mismatched plant (main.cpp, IPILC_M4_ADAPTIVE): what adaptation adds.
$(BUILD)/adaptive.elf: $(BUILD)/adaptive.o $(BUILD)/startup.o $(HERE)/link.ld
	$(CXX) $(LDFLAGS) -o $@ $(BUILD)/adaptive.o $(BUILD)/startup.o

$(BUILD)/adaptive.o: $(HERE)/main.cpp $(wildcard $(ROOT)/cpp/include/ipilc/*.hpp $(ROOT)/cpp/include/ipilc/detail/*.hpp) | $(BUILD)
	$(CXX) $(CXXFLAGS) -DIPILC_M4_ADAPTIVE -c -o $@ $<

# Case 2 with actuator limits that bind (main.cpp, IPILC_M4_CONSTRAINED): what the sample QP adds.
$(BUILD)/constrained.elf: $(BUILD)/constrained.o $(BUILD)/startup.o $(HERE)/link.ld
	$(CXX) $(LDFLAGS) -o $@ $(BUILD)/constrained.o $(BUILD)/startup.o

$(BUILD)/constrained.o: $(HERE)/main.cpp $(wildcard $(ROOT)/cpp/include/ipilc/*.hpp $(ROOT)/cpp/include/ipilc/detail/*.hpp) | $(BUILD)
	$(CXX) $(CXXFLAGS) -DIPILC_M4_CONSTRAINED -c -o $@ $<

# The Wood-Berry column, 2 outputs and 2 inputs (main.cpp, IPILC_M4_WOOD_BERRY): the multivariable step.
$(BUILD)/wood-berry.elf: $(BUILD)/wood-berry.o $(BUILD)/startup.o $(HERE)/link.ld
	$(CXX) $(LDFLAGS) -o $@ $(BUILD)/wood-berry.o $(BUILD)/startup.o

$(BUILD)/wood-berry.o: $(HERE)/main.cpp $(wildcard $(ROOT)/cpp/include/ipilc/*.hpp $(ROOT)/cpp/include/ipilc/detail/*.hpp) | $(BUILD)
	$(CXX) $(CXXFLAGS) -DIPILC_M4_WOOD_BERRY -c -o $@ $<

# The column with the research code's input box (main.cpp, IPILC_M4_WOOD_BERRY and IPILC_M4_BOX):
# what the multivariable sample QP adds.
$(BUILD)/wood-berry-box.elf: $(BUILD)/wood-berry-box.o $(BUILD)/startup.o $(HERE)/link.ld
	$(CXX) $(LDFLAGS) -o $@ $(BUILD)/wood-berry-box.o $(BUILD)/startup.o

$(BUILD)/wood-berry-box.o: $(HERE)/main.cpp $(wildcard $(ROOT)/cpp/include/ipilc/*.hpp $(ROOT)/cpp/include/ipilc/detail/*.hpp) | $(BUILD)
	$(CXX) $(CXXFLAGS) -DIPILC_M4_WOOD_BERRY -DIPILC_M4_BOX -c -o $@ $<

# The column with y2's overshoot limited (main.cpp, IPILC_M4_WOOD_BERRY and IPILC_M4_OUTPUT_LIMITS):
# what the output rows add.
$(BUILD)/wood-berry-limited.elf: $(BUILD)/wood-berry-limited.o $(BUILD)/startup.o $(HERE)/link.ld
	$(CXX) $(LDFLAGS) -o $@ $(BUILD)/wood-berry-limited.o $(BUILD)/startup.o

$(BUILD)/wood-berry-limited.o: $(HERE)/main.cpp $(wildcard $(ROOT)/cpp/include/ipilc/*.hpp $(ROOT)/cpp/include/ipilc/detail/*.hpp) | $(BUILD)
	$(CXX) $(CXXFLAGS) -DIPILC_M4_WOOD_BERRY -DIPILC_M4_OUTPUT_LIMITS -c -o $@ $<

$(BUILD)/baseline.o: $(HERE)/main.cpp $(wildcard $(ROOT)/cpp/include/ipilc/*.hpp $(ROOT)/cpp/include/ipilc/detail/*.hpp) | $(BUILD)
	$(CXX) $(CXXFLAGS) -DIPILC_M4_BASELINE -c -o $@ $<

.PHONY: size
size: $(BUILD)/ipilc-m4.elf $(BUILD)/baseline.elf $(BUILD)/adaptive.elf $(BUILD)/constrained.elf $(BUILD)/wood-berry.elf \
      $(BUILD)/wood-berry-box.elf $(BUILD)/wood-berry-limited.elf
	$(SIZE) $^

$(BUILD)/main.o: $(HERE)/main.cpp $(wildcard $(ROOT)/cpp/include/ipilc/*.hpp $(ROOT)/cpp/include/ipilc/detail/*.hpp) | $(BUILD)
	$(CXX) $(CXXFLAGS) -c -o $@ $<

$(BUILD)/startup.o: $(HERE)/startup.c | $(BUILD)
	$(CC) $(CFLAGS) -c -o $@ $<

$(BUILD):
	mkdir -p $@

.PHONY: clean
clean:
	rm -rf $(BUILD)
