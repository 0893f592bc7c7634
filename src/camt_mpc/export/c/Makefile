# Makefile of the exported camt-mpc controller (C99, libm only).
#   make            static library libcamt_mpc.a and shared library libcamt_mpc.so
#   make check      compile with the strict flags (the same as the default build)
#   make size       code and static data size of the objects (binutils size)
CC ?= gcc
CFLAGS ?= -std=c99 -O2 -Wall -Wextra -pedantic -Werror
PICFLAGS = -fPIC
SRC = camt_data.c camt_solver.c camt_ctrl.c
OBJ = $(SRC:.c=.o)

all: libcamt_mpc.a libcamt_mpc.so

%.o: %.c camt_mpc.h camt_solver.h camt_data.h
	$(CC) $(CFLAGS) $(PICFLAGS) -c $< -o $@

libcamt_mpc.a: $(OBJ)
	ar rcs $@ $(OBJ)

libcamt_mpc.so: $(OBJ)
	$(CC) -shared -o $@ $(OBJ) -lm

check: all

size: $(OBJ)
	size $(OBJ)

clean:
	rm -f $(OBJ) libcamt_mpc.a libcamt_mpc.so

.PHONY: all check size clean
