// The leaderboard's sorting, filters and theme. The pages read whole without it; with it, the view is kept in the
// URL's query (profile, observes, submissions, sort), so a link or a reload shows the same rows in the same order.
"use strict";

(function () {
  const query = () => new URLSearchParams(window.location.search);

  function save(params) {
    const text = params.toString();
    window.history.replaceState(null, "", text ? "?" + text : window.location.pathname);
  }

  // ---- sorting: a table's row groups (a measured row with the paper's under it) by a column's values
  function value(group, column) {
    const cell = group.rows[0].cells[column];
    return cell && cell.dataset.value !== undefined ? parseFloat(cell.dataset.value) : null;
  }

  function sortTable(table, column, direction) {
    const groups = Array.from(table.tBodies);
    groups.sort(function (a, b) {
      const x = value(a, column), y = value(b, column);
      if (x === null || y === null) return (x === null) - (y === null);
      return direction === "asc" ? x - y : y - x;
    });
    groups.forEach(function (g) { table.appendChild(g); });
    table.querySelectorAll("th").forEach(function (th) {
      th.setAttribute("aria-sort", Number(th.dataset.column) === column ?
        (direction === "asc" ? "ascending" : "descending") : "none");
    });
  }

  function setUpSorting() {
    document.querySelectorAll("table.board").forEach(function (table) {
      table.querySelectorAll("th").forEach(function (th) {
        const button = document.createElement("button");
        button.type = "button";
        button.append(...th.childNodes);
        th.append(button);
        th.setAttribute("aria-sort", "none");
        button.addEventListener("click", function () {
          const column = Number(th.dataset.column);
          const direction = th.getAttribute("aria-sort") === "descending" ? "asc" : "desc";
          sortTable(table, column, direction);
          const params = query();
          params.set("sort", [table.id, column, direction].join("."));
          save(params);
        });
      });
    });
    const sort = (query().get("sort") || "").split(".");
    const table = sort.length === 3 ? document.getElementById(sort[0]) : null;
    if (table && table.matches("table.board")) sortTable(table, Number(sort[1]), sort[2] === "asc" ? "asc" : "desc");
  }

  // ---- filters: profile, what a row observes, submissions only
  function applyFilters(form) {
    const params = query();
    const profile = params.get("profile") || "";
    const kinds = Array.from(form.querySelectorAll("input[name=observes]")).map(function (i) { return i.value; });
    const observes = params.has("observes") ? params.get("observes").split(",") : kinds;
    const only = params.get("submissions") === "only";
    form.elements.profile.value = profile;
    form.querySelectorAll("input[name=observes]").forEach(function (i) { i.checked = observes.includes(i.value); });
    form.elements.submissions.checked = only;
    document.querySelectorAll(".chapter[data-profile]").forEach(function (chapter) {
      chapter.hidden = profile !== "" && chapter.dataset.profile !== profile;
    });
    let shown = 0, total = 0;
    document.querySelectorAll("tbody[data-kind], .runs li[data-kind]").forEach(function (row) {
      row.hidden = !observes.includes(row.dataset.kind) || (only && !row.hasAttribute("data-submission") &&
                                                            row.tagName === "TBODY");
      if (row.tagName === "LI") { total += 1; shown += row.hidden ? 0 : 1; }
    });
    document.querySelectorAll(".part[data-block]").forEach(function (part) {
      const rows = part.querySelectorAll("tbody[data-kind]");
      part.hidden = rows.length > 0 && Array.from(rows).every(function (r) { return r.hidden; });
    });
    form.querySelector("output").value = shown + " of " + total + " runs shown";
  }

  function setUpFilters() {
    const form = document.querySelector("form.filters");
    if (!form) return;
    form.hidden = false;
    form.addEventListener("change", function () {
      const params = query();
      const kinds = form.querySelectorAll("input[name=observes]");
      const checked = Array.from(kinds).filter(function (i) { return i.checked; }).map(function (i) { return i.value; });
      const set = function (name, v) { if (v) params.set(name, v); else params.delete(name); };
      set("profile", form.elements.profile.value);
      set("observes", checked.length === kinds.length ? "" : checked.join(",") || "none");
      set("submissions", form.elements.submissions.checked ? "only" : "");
      save(params);
      applyFilters(form);
    });
    applyFilters(form);
  }

  // ---- theme: the system's, or the one chosen here (kept in localStorage)
  function setUpTheme() {
    const button = document.querySelector("button.theme");
    const root = document.documentElement;
    let stored = null;
    try { stored = window.localStorage.getItem("ota-theme"); } catch (e) { stored = null; }
    if (stored === "light" || stored === "dark") root.dataset.theme = stored;
    button.hidden = false;
    button.addEventListener("click", function () {
      const dark = root.dataset.theme ? root.dataset.theme === "dark" :
        window.matchMedia("(prefers-color-scheme: dark)").matches;
      root.dataset.theme = dark ? "light" : "dark";
      try { window.localStorage.setItem("ota-theme", root.dataset.theme); } catch (e) { /* file:// may refuse */ }
    });
  }

  setUpTheme();
  setUpSorting();
  setUpFilters();
})();
