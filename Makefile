# w3dc — one Makefile, build variants in build/$(config).
#
#   make                    build build/bin/w3dc and build/bin/w3dc-server (release),
#                           and the WebAssembly decoders when the toolchain is here
#   make config=debug|release|sanitize|fuzz
#   make test               every test suite; ends with "N passed, N failed, N skipped"
#   make deps               install what is missing (Debian packages, npm test driver)
#   make run                build, prepare demo content, serve http://localhost:8080
#   make content            build the demo packages into content/
#   make bench              benchmarks, as ratios to the baselines each issue names
#   make fuzz               libFuzzer targets (clang), FUZZ_SECONDS each
#
# BUILD may be overridden so that several builds can run side by side.

config ?= release
BUILD  ?= build/$(config)
BIN    := $(BUILD)/bin

CC ?= cc
ifeq ($(config),fuzz)
CC := clang
endif

PKGS := libuv libmicrohttpd libcjson zlib osmesa assimp hiredis
PKG_CFLAGS := $(shell pkg-config --cflags $(PKGS) 2>/dev/null)
PKG_LIBS   := $(shell pkg-config --libs $(PKGS) 2>/dev/null)

WARN     := -Wall -Wextra -Wshadow -Wstrict-prototypes -Wvla
CFLAGS_release  := -O2 -g
CFLAGS_debug    := -O0 -g3
CFLAGS_sanitize := -O1 -g -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined
CFLAGS_fuzz     := -O1 -g -fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
LDFLAGS_sanitize := -fsanitize=address,undefined
LDFLAGS_fuzz     := -fsanitize=address,undefined

ifeq ($(werror),1)
WARN += -Werror
endif

CPPFLAGS += -Idecoders -Irender -Iserver -Itools -Iutil -I/usr/include/stb -D_GNU_SOURCE
CFLAGS   += -std=c11 $(WARN) $(CFLAGS_$(config)) $(PKG_CFLAGS) -MMD -MP
LDFLAGS  += $(LDFLAGS_$(config))
LDLIBS   += $(PKG_LIBS) -lm -lpthread

# Each folder is a static library; main.c files are the thin mains.
DECODER_SRC := $(wildcard decoders/*.c)
UTIL_SRC    := $(wildcard util/*.c)
RENDER_SRC  := $(wildcard render/*.c)
SERVER_SRC  := $(filter-out server/main.c,$(wildcard server/*.c))
TOOLS_SRC   := $(filter-out tools/main.c,$(wildcard tools/*.c))
UNIT_SRC    := $(wildcard tests/unit/*.c)
FUZZ_SRC    := $(wildcard tests/fuzz/fuzz_*.c)

obj = $(patsubst %.c,$(BUILD)/obj/%.o,$(1))

LIB_DECODERS := $(BUILD)/lib/libw3dc.a
LIB_UTIL     := $(BUILD)/lib/libw3dc_util.a
LIB_RENDER   := $(BUILD)/lib/libw3dc_render.a
LIB_SERVER   := $(BUILD)/lib/libw3dc_server.a
LIB_TOOLS    := $(BUILD)/lib/libw3dc_tools.a
# Link order: users before what they use.
ALL_LIBS := $(LIB_TOOLS) $(LIB_SERVER) $(LIB_RENDER) $(LIB_DECODERS) $(LIB_UTIL)

W3DC        := $(BIN)/w3dc
W3DC_SERVER := $(BIN)/w3dc-server
UNIT_TESTS  := $(BIN)/unit-tests
FUZZ_NAMES  := $(patsubst tests/fuzz/fuzz_%.c,%,$(FUZZ_SRC))
REPLAYS     := $(patsubst %,$(BIN)/replay_%,$(FUZZ_NAMES))
PROGRAMS    := $(W3DC) $(UNIT_TESTS) $(REPLAYS) $(if $(wildcard server/main.c),$(W3DC_SERVER))

# The WebAssembly decoders (docs/HACKING.md): the decoders' own sources and
# decoders/wasm/ built by Debian's clang for wasm32-wasi, when wasm-ld,
# wasi-libc and clang's wasm32 runtime are installed (make deps installs
# them).  The module lands in www/wasm/ under its content hash, and
# www/wasm/decoders.js names it for www/js/decoders/wasm.js.
WASM_CC  := clang
WASM_TOOLCHAIN := $(and $(shell command -v wasm-ld),$(wildcard /usr/lib/wasm32-wasi/libc.a),\
  $(wildcard $(shell $(WASM_CC) -print-resource-dir 2>/dev/null)/lib/wasi/libclang_rt.builtins-wasm32.a))
WASM_SRC := decoders/wasm/wasm.c decoders/anm.c decoders/xform.c decoders/bba.c \
  decoders/vbuf.c decoders/vbuf_sc3dmc.c \
  $(filter-out decoders/sc3dmc_encode.c,$(wildcard decoders/sc3dmc_*.c))
# -ffp-contract=off: no fused multiply-adds, so floats equal the native
# build's and the JS decoders'.  Asserts stay, as in the native release build.
# -flto: the link inlines the candidate gathering and the visited list into
# the connectivity decoder (3-4 % less decode time in node).
WASM_FLAGS := --target=wasm32-wasi --sysroot=/usr -isystem /usr/include/wasm32-wasi \
  -std=c11 $(WARN) -O2 -flto -ffp-contract=off -Idecoders -MMD -MP
WASM_LDFLAGS := -L/usr/lib/wasm32-wasi -mexec-model=reactor -Wl,--strip-all
WASM_OBJ := $(patsubst %.c,$(BUILD)/wasm/%.o,$(WASM_SRC))
WASM_OUT := www/wasm/decoders.js

# The viewer page's script (docs/HACKING.md): main.js and every module it
# imports, in one file made by Debian's esbuild (make deps installs it), next
# to them so that the URLs they make from import.meta.url stay the same.
# The decoders and the live player stay modules of their own, loaded when
# needed, as before.
ESBUILD := esbuild
WWW_BUNDLE := www/js/main.bundle.js

.PHONY: all deps test test-quick run content bench fuzz clean wasm
all: $(PROGRAMS) $(WWW_BUNDLE) $(if $(WASM_TOOLCHAIN),wasm)
	@mkdir -p build && ln -sfn $(if $(filter build/%,$(BIN)),$(patsubst build/%,%,$(BIN)),$(abspath $(BIN))) build/bin

$(BUILD)/obj/%.o: %.c
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) $(CFLAGS) -c $< -o $@

$(BUILD)/lib/lib%.a:
	@mkdir -p $(dir $@)
	rm -f $@
	$(if $^,ar rcs $@ $^,ar rcs $@)

$(LIB_DECODERS): $(call obj,$(DECODER_SRC))
$(LIB_UTIL):     $(call obj,$(UTIL_SRC))
$(LIB_RENDER):   $(call obj,$(RENDER_SRC))
$(LIB_SERVER):   $(call obj,$(SERVER_SRC))
$(LIB_TOOLS):    $(call obj,$(TOOLS_SRC))

$(W3DC): $(call obj,tools/main.c) $(ALL_LIBS)
	@mkdir -p $(dir $@)
	$(CC) $(LDFLAGS) $^ $(LDLIBS) -o $@

$(W3DC_SERVER): $(call obj,server/main.c) $(ALL_LIBS)
	@mkdir -p $(dir $@)
	$(CC) $(LDFLAGS) $^ $(LDLIBS) -o $@

$(UNIT_TESTS): $(call obj,$(UNIT_SRC)) $(ALL_LIBS)
	@mkdir -p $(dir $@)
	$(CC) $(LDFLAGS) $^ $(LDLIBS) -o $@

# Corpus replay (make test): each fuzz target with a plain main.  The
# targets' objects are reached only through these pattern rules; keep them,
# or every make would rebuild the replays.
.SECONDARY: $(patsubst %,$(BUILD)/obj/tests/fuzz/fuzz_%.o,$(FUZZ_NAMES)) $(call obj,tests/fuzz/replay.c)
$(BIN)/replay_%: $(BUILD)/obj/tests/fuzz/fuzz_%.o $(call obj,tests/fuzz/replay.c) $(ALL_LIBS)
	@mkdir -p $(dir $@)
	$(CC) $(LDFLAGS) $^ $(LDLIBS) -o $@

# libFuzzer targets: build/fuzz/bin/fuzz_<name>.
$(BUILD)/bin/fuzz_%: $(BUILD)/obj/tests/fuzz/fuzz_%.o $(ALL_LIBS)
	@mkdir -p $(dir $@)
	$(CC) -fsanitize=fuzzer $(LDFLAGS) $^ $(LDLIBS) -o $@

$(BUILD)/wasm/%.o: %.c
	@mkdir -p $(dir $@)
	$(WASM_CC) $(WASM_FLAGS) -c $< -o $@

$(BUILD)/wasm/w3dc.wasm: $(WASM_OBJ)
	$(WASM_CC) $(WASM_FLAGS) $(WASM_LDFLAGS) $^ -o $@

# A new module gets a new name, so the server can say it never changes.
$(WASM_OUT): $(BUILD)/wasm/w3dc.wasm
	@mkdir -p $(dir $@)
	@name=w3dc.$$(sha256sum $< | cut -c1-16).wasm; \
	  cp $< $(dir $@)$$name.tmp$$$$ && mv $(dir $@)$$name.tmp$$$$ $(dir $@)$$name && \
	  find $(dir $@) -name 'w3dc.*.wasm' ! -name $$name -delete && \
	  printf '%s\n' '// Generated by make: the WebAssembly decoders, named by content.' \
	    "export const wasmFile = '$$name';" > $@.tmp$$$$ && mv $@.tmp$$$$ $@

wasm: $(WASM_OUT)

$(WWW_BUNDLE): $(filter-out $(WWW_BUNDLE),$(wildcard www/js/*.js))
	@command -v $(ESBUILD) >/dev/null || { echo "make: $(ESBUILD) is missing (make deps installs it)"; exit 1; }
	$(ESBUILD) www/js/main.js --bundle --format=esm '--external:./decoders/*' --external:./liveplay.js \
	  --log-level=warning --outfile=$@.tmp$$$$.js && mv $@.tmp$$$$.js $@

FUZZ_SECONDS ?= 60
fuzz:
	$(MAKE) config=fuzz $(patsubst %,build/fuzz/bin/fuzz_%,$(FUZZ_NAMES))
	tests/fuzz/run.sh build/fuzz/bin $(FUZZ_SECONDS)

deps:
	@tools/deps.sh

test: all
	@W3DC_BIN=$(abspath $(BIN)) W3DC_CONFIG=$(config) tests/run.sh $(SUITES)

content: all
	@W3DC_BIN=$(abspath $(BIN)) tools/content.sh content

# make run LISTEN=0.0.0.0:9090: where the server listens (HOST:PORT, or
# unix:PATH as --listen takes it).
LISTEN ?= 127.0.0.1:8080
run: deps all content
	$(W3DC_SERVER) --config config/w3dc.json --content content --listen $(LISTEN)

bench: all
	@W3DC_BIN=$(abspath $(BIN)) bench/run.sh

clean:
	rm -rf build www/wasm $(WWW_BUNDLE)

-include $(shell find $(BUILD)/obj $(BUILD)/wasm -name '*.d' 2>/dev/null)

# The long load runs (about 9 minutes): 1000 keep-alive connections for 60 s
# per route, 500 slow-loris connections, a 5-minute RSS soak.
.PHONY: soak
soak: all
	@W3DC_BIN=$(abspath $(BIN)) tests/load/soak.sh
