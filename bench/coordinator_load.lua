-- wrk script of bench/coordinator_load.sh: a paced (closed-loop) GET load and one JSON line of results.
--
-- wrk sends a connection's next request only after its response and this script's delay(), so
-- with C connections each waiting about D ms, the offered rate is about C * 1000 / D requests/s;
-- D = C * 1000 / rate. Each wait is D times a uniform factor in [1 - jitter, 1 + jitter] so the
-- connections drift apart, and a connection's first wait is uniform in [0, D) so they do not
-- start in one burst (wrk calls delay() before a connection's first request too).
--
-- Settings, as `key=value` arguments after `--` or else environment variables:
--   connections= / WRK_CONNECTIONS   the -c given to wrk (wrk does not tell the script)   required
--   threads=     / WRK_THREADS       the -t given to wrk                                 default 1
--   rate=        / WRK_RATE          total offered requests/s over all connections       required
--   jitter=      / WRK_JITTER        relative jitter of each wait                        default 0.1
--   path=        / WRK_PATH          request target (default: the URL's)
--   header=N:V   / WRK_HEADERS       extra request headers; WRK_HEADERS holds several, split by "\n"
--   expect_bytes=/ WRK_EXPECT_BYTES  body length every response must have (else counted) default: unchecked
--
-- IMPORTANT: done() prints exactly one line starting with "WRK_RESULT " followed by JSON:
--   {"requests", "duration_s", "achieved_rps", "p50_ms", "p90_ms", "p99_ms", "p999_ms", "max_ms",
--    "mean_ms", "bytes", "errors" (connect+read+write+timeout+status), "errors_connect", "errors_read",
--    "errors_write", "errors_timeout", "errors_status" (wrk's count: status > 399),
--    "non_2xx" (this script's count: status outside 200..299), "wrong_length", "responses"}
-- coordinator_load.sh parses that line.

local settings = {}

local function setting(name, env)
  if settings[name] ~= nil then return settings[name] end
  return os.getenv(env)
end

local function parseArgs(args)
  local headers = {}
  for _, arg in ipairs(args or {}) do
    local key, value = arg:match("^([%w_]+)=(.*)$")
    if not key then error("coordinator_load.lua: expected key=value, got '" .. arg .. "'") end
    if key == "header" then headers[#headers + 1] = value else settings[key] = value end
  end
  local fromEnv = os.getenv("WRK_HEADERS")
  if fromEnv then
    for line in fromEnv:gmatch("[^\n]+") do headers[#headers + 1] = line end
  end
  for _, line in ipairs(headers) do
    local name, value = line:match("^%s*([^:]+):%s*(.-)%s*$")
    if not name then error("coordinator_load.lua: header must be 'Name: value', got '" .. line .. "'") end
    wrk.headers[name] = value
  end
  local path = setting("path", "WRK_PATH")
  if path and path ~= "" then wrk.path = path end
end

local function number(name, env, default)
  local text = setting(name, env)
  if text == nil or text == "" then
    if default == nil then error("coordinator_load.lua: " .. name .. "= (or " .. env .. ") is required") end
    return default
  end
  local value = tonumber(text)
  if value == nil then error("coordinator_load.lua: " .. name .. " must be a number, got '" .. text .. "'") end
  return value
end

-- Main thread: remember the threads so done() can add up their counters.
local threads = {}
local nextId = 0

function setup(thread)
  nextId = nextId + 1
  thread:set("thread_id", nextId)
  threads[#threads + 1] = thread
end

-- Per thread (each wrk thread has its own Lua state; these globals are read back by done()).
non2xx = 0
wrongLength = 0
responses = 0
thread_id = 0

local period_ms, jitter, expectBytes
local firstWaits = 0  -- this thread's connections still waiting for their first request

function init(args)
  parseArgs(args)
  local connections = number("connections", "WRK_CONNECTIONS")
  local rate = number("rate", "WRK_RATE")
  local threadCount = number("threads", "WRK_THREADS", 1)
  if connections < 1 or rate <= 0 or threadCount < 1 then
    error("coordinator_load.lua: connections, threads and rate must be positive")
  end
  period_ms = connections * 1000 / rate
  jitter = number("jitter", "WRK_JITTER", 0.1)
  if jitter < 0 or jitter >= 1 then error("coordinator_load.lua: jitter must be in [0, 1)") end
  expectBytes = number("expect_bytes", "WRK_EXPECT_BYTES", -1)
  firstWaits = math.floor(connections / threadCount)
  -- Different seeds per thread; wrk sets thread_id in setup() before init() runs.
  math.randomseed(os.time() * 97 + thread_id * 7919)
end

function delay()
  if firstWaits > 0 then
    firstWaits = firstWaits - 1
    return math.floor(math.random() * period_ms)
  end
  local wait = period_ms * (1 + jitter * (2 * math.random() - 1))
  return math.floor(wait + 0.5)
end

function response(status, headers, body)
  responses = responses + 1
  if status < 200 or status > 299 then non2xx = non2xx + 1 end
  if expectBytes >= 0 and (body == nil or #body ~= expectBytes) then wrongLength = wrongLength + 1 end
end

local function ms(us) return us / 1000.0 end

function done(summary, latency, requests)
  local non, wrong, seen = 0, 0, 0
  for _, thread in ipairs(threads) do
    non = non + (thread:get("non2xx") or 0)
    wrong = wrong + (thread:get("wrongLength") or 0)
    seen = seen + (thread:get("responses") or 0)
  end
  local e = summary.errors
  local duration_s = summary.duration / 1e6
  local fields = {
    string.format('"requests":%d', summary.requests),
    string.format('"responses":%d', seen),
    string.format('"duration_s":%.3f', duration_s),
    string.format('"achieved_rps":%.1f', duration_s > 0 and summary.requests / duration_s or 0),
    string.format('"p50_ms":%.3f', ms(latency:percentile(50))),
    string.format('"p90_ms":%.3f', ms(latency:percentile(90))),
    string.format('"p99_ms":%.3f', ms(latency:percentile(99))),
    string.format('"p999_ms":%.3f', ms(latency:percentile(99.9))),
    string.format('"max_ms":%.3f', ms(latency.max)),
    string.format('"mean_ms":%.3f', ms(latency.mean)),
    string.format('"bytes":%d', summary.bytes),
    string.format('"errors":%d', e.connect + e.read + e.write + e.timeout + e.status),
    string.format('"errors_connect":%d', e.connect),
    string.format('"errors_read":%d', e.read),
    string.format('"errors_write":%d', e.write),
    string.format('"errors_timeout":%d', e.timeout),
    string.format('"errors_status":%d', e.status),
    string.format('"non_2xx":%d', non),
    string.format('"wrong_length":%d', wrong),
  }
  io.write("WRK_RESULT {" .. table.concat(fields, ",") .. "}\n")
end
