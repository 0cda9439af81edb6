-- Drives `safegpt lsp` from Neovim's built-in LSP client (Neovim 0.7 and later), headless.
-- Inputs from the environment: SAFEGPT_BIN, SCN_FILE, RESULT_FILE, HOVER_LINE, HOVER_CHAR,
-- FIX_LINE (0-based) and FIX_TEXT (the line that fixes the error). Writes one JSON object.
local bin, file, out = os.getenv('SAFEGPT_BIN'), os.getenv('SCN_FILE'), os.getenv('RESULT_FILE')
local result = { diagnostics = {}, hover = vim.NIL, cleared = false }

local function finish()
  local f = io.open(out, 'w')
  f:write(vim.fn.json_encode(result))
  f:close()
  vim.cmd('qa!')
end

local ok, err = pcall(function()
  vim.cmd('edit ' .. vim.fn.fnameescape(file))
  local buf = vim.api.nvim_get_current_buf()
  local id = vim.lsp.start_client({
    name = 'safegpt',
    cmd = { bin, 'lsp' },
    root_dir = vim.fn.fnamemodify(file, ':h'),
  })
  vim.lsp.buf_attach_client(buf, id)
  result.published = vim.wait(60000, function() return #vim.diagnostic.get(buf) > 0 end, 50)
  for _, d in ipairs(vim.diagnostic.get(buf)) do
    local code = d.code
    if code == nil and d.user_data and d.user_data.lsp then code = d.user_data.lsp.code end
    table.insert(result.diagnostics, { code = code, lnum = d.lnum, col = d.col, message = d.message })
  end
  local client = vim.lsp.get_client_by_id(id)
  local params = {
    textDocument = { uri = vim.uri_from_bufnr(buf) },
    position = { line = tonumber(os.getenv('HOVER_LINE')), character = tonumber(os.getenv('HOVER_CHAR')) },
  }
  local hover = client.request_sync('textDocument/hover', params, 20000, buf)
  if hover and hover.result and hover.result.contents then
    result.hover = hover.result.contents.value or vim.NIL
  end
  local line = tonumber(os.getenv('FIX_LINE'))
  vim.api.nvim_buf_set_lines(buf, line, line + 1, false, { os.getenv('FIX_TEXT') })
  result.cleared = vim.wait(60000, function() return #vim.diagnostic.get(buf) == 0 end, 50)
  vim.lsp.stop_client(id)
end)
if not ok then result.error = tostring(err) end
finish()
