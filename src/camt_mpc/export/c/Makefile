# Makefile of the exported camt-mpc controller (C99, libm only).
#   make            static library libcamt_mpc.a and shared library libcamt_mpc.so
#   make check      compile with the strict flags alone (-O2)
#   make size       code and static data size of the objects (binutils size)
# OPT: the optimisation level after the -O2 of CFLAGS (-O3 gives the -O2 results bit for bit in
# ISO C mode and is faster); MARCH: the target, e.g. MARCH=-march=native on the host, or for a
# Cortex-R5F: CC=arm-none-eabi-gcc MARCH="-mcpu=cortex-r5 -mfpu=vfpv3-d16 -mfloat-abi=hard"
CC ?= gcc
CFLAGS ?= -std=c99 -O2 -Wall -Wextra -pedantic -Werror
OPT ?= -O3
MARCH ?=
PICFLAGS = -fPIC
SRC = camt_data.c camt_solver.c camt_ctrl.c
OBJ = $(SRC:.c=.o)

all: libcamt_mpc.a libcamt_mpc.so

%.o: %.c camt_mpc.h camt_solver.h camt_data.h
	$(CC) $(CFLAGS) $(OPT) $(MARCH) $(PICFLAGS) -c $< -o $@

libcamt_mpc.a: $(OBJ)
	ar rcs $@ $(OBJ)

libcamt_mpc.so: $(OBJ)
	$(CC) -shared -o $@ $(OBJ) -lm

check:
	for f in $(SRC); do $(CC) $(CFLAGS) -c $$f -o /dev/null || exit 1; done

size: $(OBJ)
	size $(OBJ)

clean:
	rm -f $(OBJ) libcamt_mpc.a libcamt_mpc.so

.PHONY: all check size clean
