"""Report texts in Chinese (``--lang zh``); English is the source language.

Chinese text is set in reportlab's built-in Adobe CID font STSong-Light, so no font file is
assumed on the system or shipped with the project.
"""

from __future__ import annotations

ZH = {
    "Change report: {0}": "变化检测报告：{0}",
    "Before survey": "前期航测",
    "After survey": "后期航测",
    "Operator": "操作员",
    "Report date": "报告日期",
    "Software": "软件",
    "CRS": "坐标系",
    "<b>{0} changed regions</b>, {1:.2f} m² changed": "<b>{0} 个变化区域</b>，变化面积 {1:.2f} 平方米",
    " ({0:.2f} % of the {1:.0f} m² common coverage).": "（占 {1:.0f} 平方米 共同覆盖区的 {0:.2f} %）。",
    "<b>No change was detected</b> above the threshold in the common coverage.": "<b>共同覆盖区内未检测到</b>高于阈值的变化。",
    "Overview: after DOM with the change classes": "总图：后期正射影像与变化分级",
    "Legend": "图例",
    "Coordinates in metres, EPSG:{0}. Transparent: below the threshold; white: outside the coverage.":
        "坐标单位为米，EPSG:{0}。透明：低于阈值；白色：覆盖范围以外。",
    "Before, after and change": "前期、后期与变化",
    "before": "前期", "after": "后期", "change": "变化",
    "Method and parameters": "方法与参数",
    "Parameter": "参数", "Value": "取值",
    "POS refinement": "POS 优化方法",
    "POS accuracy assumed (1σ)": "假定的 POS 精度 (1σ)",
    "GNSS 1.5 m horizontal, 1.0 m vertical, attitude 1.5° (non-RTK defaults; RTK flags override)":
        "GNSS 水平 1.5 m，高程 1.0 m，姿态 1.5°（非 RTK 默认值；有 RTK 标志时以其为准）",
    "Band weights (R, G, B)": "波段权重 (R, G, B)",
    "Threshold": "阈值",
    "Minimum region area": "最小区域面积",
    "Radiometric normalisation": "辐射归一化",
    "on": "开启", "off (paper's plain variant)": "关闭（论文原始方法）",
    "Co-registration of the epochs": "两期影像配准",
    "affine + local shift field": "仿射 + 局部位移场", "off": "关闭",
    "Ground sampling distance": "地面分辨率",
    "Accuracy": "精度",
    "Measure": "指标", "Before": "前期", "After": "后期",
    "Seam error, raw POS (median / p95 px)": "接缝误差，原始 POS（中值 / p95 像素）",
    "Seam error, refined POS (median / p95 px)": "接缝误差，优化后 POS（中值 / p95 像素）",
    "Frames": "影像数",
    "Co-registration residual (px)": "配准残差（像素）",
    "{0}: EKF innovation per exposure (px, before the update)": "{0}：各曝光点 EKF 新息（像素，更新前）",
    "Statistics and changed regions": "统计与变化区域",
    "id": "编号", "area m²": "面积（平方米）", "m²": "平方米", "centroid E": "质心 E", "centroid N": "质心 N", "lat": "纬度",
    "lon": "经度", "mean D": "平均 D", "max D": "最大 D",
    "No region to list.": "无变化区域。",
    "Atlas: region {0}": "图集：区域 {0}",
    "Region {0}: {1:.2f} m², centroid E {2} N {3} ({4:.6f}°, {5:.6f}°), mean D {6}, max D {7}":
        "区域 {0}：{1:.2f} 平方米，质心 E {2} N {3}（{4:.6f}°，{5:.6f}°），平均 D {6}，最大 D {7}",
    "Limitations": "局限性",
    "Absolute accuracy: without ground control points the position, height (scale) and heading of a whole flight are only as good as the drone's GNSS; the refinement removes the seams between frames, and the after epoch is co-registered on the before epoch, but the map as a whole may be offset by metres from its true position.":
        "绝对精度：没有地面控制点时，整个架次的位置、高度（比例尺）和航向只能达到无人机 GNSS 的精度；优化消除了像片之间的接缝，后期影像已配准到前期影像，但整幅地图可能与真实位置相差数米。",
    "Water: the river surface changes with level, turbidity and sun glint; areas that are calm water in both epochs are left out of the analysis, and changes under water are not seen.":
        "水面：河面随水位、浊度和太阳耀斑变化；两期均为平静水面的区域不参与分析，水下变化无法发现。",
    "Threshold: the change map depends on the threshold on D. The automatic value is Otsu's; the inspector should confirm each region on the before/after images before acting on it.":
        "阈值：变化图取决于 D 的阈值。自动阈值采用 Otsu 方法；巡检人员应在前后期影像上逐一确认各区域后再采取措施。",
    "Lighting: shadows and seasonal vegetation change between the flights can be detected as change.":
        "光照：两次飞行之间的阴影和植被季节变化可能被检测为变化。",
    "Waterway Inspector change report — {0}": "航道巡检变化检测报告 — {0}",
    "page {0}": "第 {0} 页",
    " and above": " 及以上",
    "class": "类别", "sev.": "等级", "comment": "备注", "unreviewed": "未审核",
    "erosion": "侵蚀", "scour": "冲刷", "deposition": "淤积", "rockfall / collapse": "落石 / 坍塌",
    "revetment or dike damage": "护岸或坝体损坏", "vegetation": "植被", "water-level effect": "水位影响",
    "false alarm": "误报", "other": "其他",
    "; computed in EPSG:{0}, deliverables *_epsg{1}.tif": "；在 EPSG:{0} 中计算，成果为 *_epsg{1}.tif",
    "drawn": "手绘", "merged": "合并", "split": "拆分",
    "(drawn by the inspector)": "（巡检人员手绘）", "(merged by the inspector)": "（巡检人员合并）",
    "(a part split off by the inspector)": "（巡检人员拆分所得）",
    "<b>{0}</b>, severity {1}: {2}": "<b>{0}</b>，严重程度 {1}：{2}",
    "Inspector review: {0} of {1} listed regions reviewed; {2} unreviewed; {3} false alarm(s) left out. "
    "Regions are grouped by class, then severity (3 = most severe).":
        "巡检审核：所列 {1} 个区域中已审核 {0} 个，未审核 {2} 个；已剔除误报 {3} 个。区域按类别分组，再按严重程度排序（3 为最严重）。",
    "The inspector drew {0} region(s) by hand, made {1} by merging and {2} by splitting; these replace the "
    "detected regions they cover.":
        "巡检人员手绘区域 {0} 个，合并得到 {1} 个，拆分得到 {2} 个；它们取代其覆盖的检测区域。",
}


def translator(lang: str):
    """A function returning the text in ``lang`` ("en" or "zh")."""
    if lang == "en":
        return lambda text: text
    if lang != "zh":
        from .errors import WaterwayError

        raise WaterwayError(f"report language {lang!r} is not available (en, zh)")
    return lambda text: ZH.get(text, text)
